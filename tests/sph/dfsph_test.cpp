// DFSPH: fluid blocks, a settling hydrostatic column, drops onto solids that never penetrate,
// bitwise determinism across thread counts, and frame times on the k dt grid.
#include <gtest/gtest.h>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>
#include <omp.h>

#include "core/error.h"
#include "sdf/primitives.h"
#include "sdf/transform.h"
#include "sph/dfsph.h"

namespace surfsup::sph {
namespace {

TEST(Dfsph, BlockParticlesMatchSplishSplashCounts) {
  const Positions x = block_particles(Eigen::Vector3d(-0.35, -0.35, 1.0), Eigen::Vector3d(0.35, 0.35, 1.6), 0.025);
  EXPECT_EQ(x.rows(), 13 * 13 * 11);
  EXPECT_NEAR(x.col(0).minCoeff(), -0.30, 1e-12);
  EXPECT_NEAR(x.col(2).maxCoeff(), 1.55, 1e-12);
  EXPECT_THROW(block_particles(Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(0.01, 1, 1), 0.025), Error);
}

TEST(Dfsph, HydrostaticColumnSettles) {
  SolverSettings s;
  s.xsph = 0.1;  // damps the sloshing of the initial collapse within the test's few seconds
  const double r = s.particle_radius, grown = s.boundary_offset * r;
  const sdf::Aabb box{Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(0.5, 0.5, 1.0)};
  // The block fills the box but for the walls' standoff (its lattice starts at it): 512 particles.
  const Positions x0 = block_particles(box.lo + Eigen::Vector3d::Constant(grown - r),
                                       Eigen::Vector3d(0.5 - grown + r, 0.5 - grown + r, 0.5), r);
  Solver solver(s, box, {}, x0, Positions::Zero(x0.rows(), 3));
  FrameDiagnostics d;
  double closest = solver.min_sdf(0), fastest_late = 0.0;
  for (int f = 0; f < 2400; ++f) {  // 12 s
    d = solver.step_frame();
    ASSERT_EQ(d.status, RunStatus::kOk) << "frame " << f;
    closest = std::min(closest, solver.min_sdf(0));
    if (f >= 2000) fastest_late = std::max(fastest_late, d.max_speed);
  }
  EXPECT_LT(d.avg_density_error, 1e-3);
  // Settled: rms speed below 3 mm/s and 99 % of the particles below 1 cm/s at 12 s. Now and then a
  // particle of the free surface slides along it into a gap of the top layer (up to 12 cm/s,
  // measured with either boundary model, at a density error of 0.1 %: inside the mean tolerance);
  // none may be launched (faster than 0.2 m/s, below the sqrt(2 g 2r) = 0.31 m/s of a particle
  // falling one diameter) in the last 2 s.
  std::vector<double> speed(static_cast<std::size_t>(solver.num_particles()));
  for (int i = 0; i < solver.num_particles(); ++i) speed[static_cast<std::size_t>(i)] = solver.velocities().row(i).norm();
  std::sort(speed.begin(), speed.end());
  EXPECT_LT(std::sqrt(solver.velocities().squaredNorm() / solver.num_particles()), 0.003);
  EXPECT_LT(speed[speed.size() * 99 / 100], 0.01);
  EXPECT_LT(fastest_late, 0.2);
  EXPECT_EQ(solver.num_particles(), x0.rows());
  // Standoff: no centre ever comes within r / 2 of a wall, and at rest the lowest centres sit about
  // one diameter up (2.2 r with the sample boundary, 2.5 r with the integral).
  EXPECT_GT(closest, 0.5 * r) << "a particle centre came within r / 2 of a wall";
  EXPECT_GT(solver.positions().col(2).minCoeff(), 1.5 * r);
  EXPECT_LT(solver.positions().col(2).minCoeff(), 3.0 * r);
}

TEST(Dfsph, WaterRestingOnASphereKeepsItsStandoff) {
  SolverSettings s;
  s.xsph = 0.1;
  const double r = s.particle_radius;
  const sdf::Aabb box{Eigen::Vector3d(-0.3, -0.3, 0.0), Eigen::Vector3d(0.3, 0.3, 1.0)};
  auto sphere = std::make_shared<sdf::Transform>(std::make_shared<sdf::Sphere>(0.2), Eigen::Vector3d(0, 0, 0.2),
                                                 Eigen::Vector3d::UnitZ(), 0.0, 1.0);
  // A slab of water just above the sphere's top; it drains round the sphere into the box.
  const Positions x0 = block_particles(Eigen::Vector3d(-0.2, -0.2, 0.46), Eigen::Vector3d(0.2, 0.2, 0.66), r);
  Solver solver(s, box, {sphere}, x0, Positions::Zero(x0.rows(), 3));
  double closest = std::min(solver.min_sdf(0), solver.min_sdf(1));
  for (int f = 0; f < 400; ++f) {  // 2 s
    ASSERT_EQ(solver.step_frame().status, RunStatus::kOk) << "frame " << f;
    closest = std::min({closest, solver.min_sdf(0), solver.min_sdf(1)});
  }
  EXPECT_GT(closest, 0.5 * r) << "a particle centre came within r / 2 of the sphere or a wall";
}

TEST(Dfsph, RefusesParticlesStartingInsideTheGrownSolid) {
  SolverSettings s;
  const sdf::Aabb box{Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(0.4, 0.4, 1.0)};
  Positions x(1, 3);
  x << 0.2, 0.2, 1.5 * s.particle_radius;  // inside the floor grown by 2 r
  try {
    Solver solver(s, box, {}, x, Positions::Zero(1, 3));
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("container walls"), std::string::npos) << e.what();
  }
  x(0, 2) = 2.0 * s.particle_radius;  // on the grown floor: accepted
  EXPECT_NO_THROW(Solver(s, box, {}, x, Positions::Zero(1, 3)));
}

// Drops a block of water onto `surface` and returns the smallest F of any particle at any frame.
// `pushed` (may be null) receives the number of push-out corrections (the safety net) over the run.
double drop_min_sdf(const sdf::SdfPtr& surface, int frames, std::vector<Positions>* history = nullptr,
                    int* pushed = nullptr) {
  SolverSettings s;
  const sdf::Aabb box{Eigen::Vector3d(-0.4, -0.4, 0.0), Eigen::Vector3d(0.4, 0.4, 1.2)};
  const Positions x0 = block_particles(Eigen::Vector3d(-0.15, -0.15, 0.7), Eigen::Vector3d(0.15, 0.15, 1.0),
                                       s.particle_radius);
  Solver solver(s, box, {surface}, x0, Positions::Zero(x0.rows(), 3));
  double m = solver.min_sdf(1);
  if (pushed) *pushed = 0;
  for (int f = 0; f < frames; ++f) {
    const FrameDiagnostics d = solver.step_frame();
    EXPECT_EQ(d.status, RunStatus::kOk);
    if (pushed) *pushed += d.pushed_out;
    m = std::min(m, solver.min_sdf(1));
    if (history) history->push_back(solver.positions());
  }
  return m;
}

sdf::SdfPtr placed(sdf::SdfPtr s, double z) {
  return std::make_shared<sdf::Transform>(std::move(s), Eigen::Vector3d(0, 0, z), Eigen::Vector3d::UnitX(), 0.3, 1.0);
}

TEST(Dfsph, DropsKeepTheirStandoffFromSphereTorusAndFunnels) {
  // The grown boundary alone holds the water off the solids, the funnels' sharp lips and an
  // opening (r2 = 0.06 m) barely wider than the standoff (2r = 0.05 m) included: the push-out, which
  // would enforce F >= r, never fires, and no centre comes within r / 2. (With the boundary
  // integral on the fluid's kernel, 4r, the push-out fired 93 times for r2 = 0.1.)
  const double r = SolverSettings{}.particle_radius;
  const int frames = 120;  // 0.6 s: the water hits the solid and spreads
  auto funnel = [](double r2) {
    return std::make_shared<sdf::Transform>(std::make_shared<sdf::Funnel>(0.3, 0.3, 0.25, r2), Eigen::Vector3d(0, 0, 0.35),
                                            Eigen::Vector3d::UnitZ(), 0.0, 1.0);
  };
  const std::vector<std::pair<const char*, sdf::SdfPtr>> solids{
      {"sphere", placed(std::make_shared<sdf::Sphere>(0.2), 0.3)},
      {"torus", placed(std::make_shared<sdf::Torus>(0.2, 0.07), 0.3)},
      {"funnel r2 = 0.1", funnel(0.1)},
      {"funnel r2 = 0.06", funnel(0.06)}};
  for (const auto& [name, solid] : solids) {
    int pushed = -1;
    EXPECT_GT(drop_min_sdf(solid, frames, nullptr, &pushed), 0.5 * r) << name;
    EXPECT_EQ(pushed, 0) << name;
  }
}

TEST(Dfsph, ArtificialViscosityLeavesUniformMotionAloneAndDissipatesShear) {
  // A block in zero gravity far from every wall. Moving uniformly, no two particles have a relative
  // velocity, so the viscosity changes nothing (bitwise); with random velocities it takes energy out.
  auto run = [](double alpha_c, bool random, Positions& x) {
    SolverSettings s;
    s.gravity.setZero();
    s.xsph = 0.0;
    s.artificial_viscosity = alpha_c;
    const sdf::Aabb box{Eigen::Vector3d(-1, -1, -1), Eigen::Vector3d(1, 1, 1)};
    const Positions x0 = block_particles(Eigen::Vector3d(-0.15, -0.15, -0.15), Eigen::Vector3d(0.15, 0.15, 0.15), s.particle_radius);
    Positions v0(x0.rows(), 3);
    std::uint64_t state = 12345;
    for (Eigen::Index i = 0; i < v0.rows(); ++i)
      for (int k = 0; k < 3; ++k) {
        state = state * 6364136223846793005ULL + 1442695040888963407ULL;
        v0(i, k) = random ? static_cast<double>(state >> 11) * 0x1.0p-53 - 0.5 : 0.3 * (k + 1);  // m/s
      }
    Solver solver(s, box, {}, x0, v0);
    for (int f = 0; f < 4; ++f) EXPECT_EQ(solver.step_frame().status, RunStatus::kOk);
    x = solver.positions();
    return 0.5 * solver.velocities().squaredNorm();
  };
  Positions a, b;
  run(0.0, false, a);
  run(2.0, false, b);
  EXPECT_TRUE(a == b);
  const double plain = run(0.0, true, a), viscous = run(2.0, true, b);
  EXPECT_LT(viscous, 0.9 * plain);
}

TEST(Dfsph, IdenticalForOneAndTwoThreadsAndFramesOnTheGrid) {
  auto sphere = placed(std::make_shared<sdf::Sphere>(0.2), 0.3);
  const int saved = omp_get_max_threads();
  std::vector<Positions> one, two;
  omp_set_num_threads(1);
  drop_min_sdf(sphere, 60, &one);
  omp_set_num_threads(2);
  drop_min_sdf(sphere, 60, &two);
  omp_set_num_threads(saved);
  ASSERT_EQ(one.size(), two.size());
  for (std::size_t f = 0; f < one.size(); ++f) ASSERT_TRUE(one[f] == two[f]) << "frame " << f << " differs";

  SolverSettings s;
  const sdf::Aabb box{Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(0.5, 0.5, 1.0)};
  const Positions x0 = block_particles(Eigen::Vector3d(0.1, 0.1, 0.3), Eigen::Vector3d(0.4, 0.4, 0.6), s.particle_radius);
  Solver solver(s, box, {}, x0, Positions::Zero(x0.rows(), 3));
  for (int k = 1; k <= 40; ++k) {
    const FrameDiagnostics d = solver.step_frame();
    EXPECT_EQ(d.frame, k);
    EXPECT_EQ(d.time, k * s.frame_dt);
    EXPECT_GE(d.steps, 1);
  }
}

}  // namespace
}  // namespace surfsup::sph
