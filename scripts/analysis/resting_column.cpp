// The resting column of Dfsph.HydrostaticColumnSettles run to 12 s with either boundary model
// (argument 1: sample, 0: integral): rms / 99th percentile / largest speed and the lowest centre
// every second, and every frame after 5 s in which a particle is faster than 3 cm/s (which one, where).
// The figures of results/sph/standoff.md ("Resting column"). Build (after scripts/setup) and run from the
// repository root:
//   g++ -O2 -march=native -std=c++20 -fopenmp -I. -Ibuild/core/generated -I/usr/include/eigen3 -I/usr/include/hdf5/serial scripts/analysis/resting_column.cpp -o /tmp/resting_column build/sph/libsurfsup_sph.a build/sdf/libsurfsup_sdf.a build/io/libsurfsup_io.a build/ad/libsurfsup_ad.a build/core/libsurfsup_core.a -L/usr/lib/x86_64-linux-gnu/hdf5/serial -lhdf5 -lfmt -lpng -lz -ltomlplusplus -lglog -lceres
//   /tmp/resting_column 1
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <vector>
#include "sph/dfsph.h"
using namespace surfsup;
int main(int argc, char** argv) {
  sph::SolverSettings s;
  s.xsph = 0.1;
  if (argc > 1) s.boundary_model = std::atoi(argv[1]) ? sph::BoundaryModel::kSample : sph::BoundaryModel::kIntegral;
  const double r = s.particle_radius, grown = s.boundary_offset * r;
  const sdf::Aabb box{Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(0.5, 0.5, 1.0)};
  const sph::Positions x0 = sph::block_particles(box.lo + Eigen::Vector3d::Constant(grown - r), Eigen::Vector3d(0.5 - grown + r, 0.5 - grown + r, 0.5), r);
  sph::Solver solver(s, box, {}, x0, sph::Positions::Zero(x0.rows(), 3));
  double closest = solver.min_sdf(0);
  for (int f = 1; f <= 2400; ++f) {
    solver.step_frame();
    closest = std::min(closest, solver.min_sdf(0));
    {
      int im = 0; double vm = 0;
      for (int i = 0; i < solver.num_particles(); ++i) if (solver.velocities().row(i).norm() > vm) { vm = solver.velocities().row(i).norm(); im = i; }
      if (vm > 0.03 && f > 1000) std::printf("  frame %d: particle %d at (%.4f %.4f %.4f) speed %.1f mm/s v (%.3f %.3f %.3f) rho %.4f, top %.4f\n", f, im, solver.positions()(im,0), solver.positions()(im,1), solver.positions()(im,2), 1e3*vm, solver.velocities()(im,0), solver.velocities()(im,1), solver.velocities()(im,2), solver.densities()[im], solver.positions().col(2).maxCoeff());
    }
    if (f % 200 == 0) {
      std::vector<double> sp(solver.num_particles());
      for (int i = 0; i < solver.num_particles(); ++i) sp[i] = solver.velocities().row(i).norm();
      std::sort(sp.begin(), sp.end());
      std::printf("t %.0f s: rms %.2f mm/s, 99%% %.2f mm/s, max %.2f mm/s, lowest centre %.4f m (%.2f r), highest %.4f, closest to a wall ever %.4f m\n", f * 0.005,
                  1e3 * std::sqrt(solver.velocities().squaredNorm() / solver.num_particles()), 1e3 * sp[sp.size() * 99 / 100], 1e3 * sp.back(),
                  solver.positions().col(2).minCoeff(), solver.positions().col(2).minCoeff() / r, solver.positions().col(2).maxCoeff(), closest);
    }
  }
}
