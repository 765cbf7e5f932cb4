// DFSPH: fluid blocks, a settling hydrostatic column, drops onto solids that never penetrate,
// bitwise determinism across thread counts, and frame times on the k dt grid.
#include <gtest/gtest.h>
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
  const sdf::Aabb box{Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(0.4, 0.4, 1.0)};
  const Positions x0 = block_particles(box.lo, Eigen::Vector3d(0.4, 0.4, 0.5), s.particle_radius);
  Solver solver(s, box, {}, x0, Positions::Zero(x0.rows(), 3));
  FrameDiagnostics d;
  for (int f = 0; f < 1600; ++f) {  // 8 s
    d = solver.step_frame();
    ASSERT_EQ(d.status, RunStatus::kOk) << "frame " << f;
  }
  EXPECT_LT(d.avg_density_error, 1e-3);
  EXPECT_LT(d.max_speed, 0.01);
  EXPECT_EQ(solver.num_particles(), x0.rows());
  const Positions& x = solver.positions();
  for (Eigen::Index i = 0; i < x.rows(); ++i) {
    EXPECT_TRUE((x.row(i).transpose().array() > box.lo.array()).all() &&
                (x.row(i).transpose().array() < box.hi.array()).all())
        << "particle " << i << " left the container";
  }
  EXPECT_GT(solver.min_sdf(0), 0.0) << "a particle is inside a wall";
}

// Drops a block of water onto `surface` and returns the smallest F of any particle at any frame.
double drop_min_sdf(const sdf::SdfPtr& surface, int frames, std::vector<Positions>* history = nullptr) {
  SolverSettings s;
  const sdf::Aabb box{Eigen::Vector3d(-0.4, -0.4, 0.0), Eigen::Vector3d(0.4, 0.4, 1.2)};
  const Positions x0 = block_particles(Eigen::Vector3d(-0.15, -0.15, 0.7), Eigen::Vector3d(0.15, 0.15, 1.0),
                                       s.particle_radius);
  Solver solver(s, box, {surface}, x0, Positions::Zero(x0.rows(), 3));
  double m = solver.min_sdf(1);
  for (int f = 0; f < frames; ++f) {
    const FrameDiagnostics d = solver.step_frame();
    EXPECT_EQ(d.status, RunStatus::kOk);
    m = std::min(m, solver.min_sdf(1));
    if (history) history->push_back(solver.positions());
  }
  return m;
}

sdf::SdfPtr placed(sdf::SdfPtr s, double z) {
  return std::make_shared<sdf::Transform>(std::move(s), Eigen::Vector3d(0, 0, z), Eigen::Vector3d::UnitX(), 0.3, 1.0);
}

TEST(Dfsph, DropsNeverPenetrateSphereTorusOrFunnel) {
  const double r = SolverSettings{}.particle_radius;
  const int frames = 120;  // 0.6 s: the water hits the solid and spreads
  EXPECT_GT(drop_min_sdf(placed(std::make_shared<sdf::Sphere>(0.2), 0.3), frames), -0.5 * r);
  EXPECT_GT(drop_min_sdf(placed(std::make_shared<sdf::Torus>(0.2, 0.07), 0.3), frames), -0.5 * r);
  auto funnel = std::make_shared<sdf::Transform>(std::make_shared<sdf::Funnel>(0.3, 0.3, 0.25, 0.06),
                                                 Eigen::Vector3d(0, 0, 0.35), Eigen::Vector3d::UnitZ(), 0.0, 1.0);
  EXPECT_GT(drop_min_sdf(funnel, frames), -0.5 * r);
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
