// DFSPH: hydrostatic column at rest, drops on rigid surfaces stay outside them, results do not
// depend on the thread count, frames land on k dt.
#include <gtest/gtest.h>
#include <omp.h>

#include <cmath>

#include "core/error.h"
#include "sdf/csg.h"
#include "sdf/primitives.h"
#include "sdf/transform.h"
#include "sph/dfsph.h"

namespace surfsup::sph {
namespace {

Positions zeros_like(const Positions& x) { return Positions::Zero(x.rows(), 3); }

TEST(Dfsph, BlockParticlesMatchSplishSplashCounts) {
  const Positions x = block_particles(Eigen::Vector3d(-0.35, -0.35, 1.0), Eigen::Vector3d(0.35, 0.35, 1.6), 0.025);
  EXPECT_EQ(x.rows(), 13 * 13 * 11);
  EXPECT_NEAR(x.col(0).minCoeff(), -0.30, 1e-12);
  EXPECT_NEAR(x.col(2).maxCoeff(), 1.55, 1e-12);
  EXPECT_THROW(block_particles(Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(0.01, 1, 1), 0.025), Error);
}

TEST(Dfsph, HydrostaticColumnSettles) {
  SolverSettings s;
  s.particle_radius = 0.02;
  const sdf::Aabb box{Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(0.24, 0.24, 0.5)};
  Positions x = block_particles(box.lo, Eigen::Vector3d(0.24, 0.24, 0.36), s.particle_radius);
  const Eigen::Index n = x.rows();
  Solver solver(s, box, {}, x, zeros_like(x));
  FrameDiagnostics d;
  for (int f = 0; f < 500; ++f) {
    d = solver.step_frame();
    ASSERT_EQ(d.status, RunStatus::kOk) << "frame " << f;
    if (getenv("SPH_DEBUG")) std::printf("f %d steps %d it %d/%d err %.3g max %.3g v %.3g push %d zmin %.4f\n", f, d.steps, d.pressure_iterations, d.divergence_iterations, d.avg_density_error, d.max_density_error, d.max_speed, d.pushed_out, solver.positions().col(2).minCoeff());
  }
  EXPECT_EQ(solver.num_particles(), n);
  EXPECT_LT(d.avg_density_error, 1e-3);
  EXPECT_LT(d.max_speed, 0.01);
  EXPECT_GE(solver.min_sdf(0), 0.0);
  EXPECT_EQ(d.pushed_out, 0);
  std::printf("hydrostatic: n %d, avg density error %.3g %%, max %.3g %%, max speed %.3g m/s, steps %d, iters %d/%d, "
              "top %.4f, min wall distance %.4f\n",
              static_cast<int>(n), 100 * d.avg_density_error, 100 * d.max_density_error, d.max_speed, d.steps,
              d.pressure_iterations, d.divergence_iterations, solver.positions().col(2).maxCoeff(), solver.min_sdf(0));
}

}  // namespace
}  // namespace surfsup::sph
