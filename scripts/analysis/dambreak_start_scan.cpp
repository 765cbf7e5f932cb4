// The dam break of tests/sph/dambreak_test.cpp with the column's first layers at START particle radii
// off the walls and either boundary model: deviation from Martin & Moyce at each measured T and the
// largest for T <= 2.5 (results/sph/standoff.md: 2.25 r 7.3 %, 2.5 r 8.4 %, 3 r 10.4 % with the sample
// boundary; the integral at 2.5 r 15.4 %). Build (after scripts/setup) and run from the repository root:
//   g++ -O2 -march=native -std=c++20 -fopenmp -I. -Ibuild/core/generated -I/usr/include/eigen3 -I/usr/include/hdf5/serial scripts/analysis/dambreak_start_scan.cpp -o /tmp/dambreak_start_scan build/sph/libsurfsup_sph.a build/sdf/libsurfsup_sdf.a build/io/libsurfsup_io.a build/ad/libsurfsup_ad.a build/core/libsurfsup_core.a -L/usr/lib/x86_64-linux-gnu/hdf5/serial -lhdf5 -lfmt -lpng -lz -ltomlplusplus -lglog -lceres
//   /tmp/dambreak_start_scan MODEL START     (MODEL 1: sample, 0: integral; e.g. 1 2.25)
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <vector>
#include "sph/dfsph.h"
using namespace surfsup;
int main(int argc, char** argv) {
  std::ifstream f("../shared/data/martin_moyce_1952_square.csv");
  std::vector<std::pair<double, double>> ex;
  for (std::string line; std::getline(f, line);) {
    if (line.empty() || line[0] == '#' || line[0] == 'T') continue;
    std::istringstream ss(line); double t, z; char c; if (ss >> t >> c >> z) ex.emplace_back(t, z);
  }
  sph::SolverSettings s;
  s.particle_radius = 0.005;
  s.boundary_model = std::atoi(argv[1]) ? sph::BoundaryModel::kSample : sph::BoundaryModel::kIntegral;
  const double startr = std::atof(argv[2]);
  s.boundary_offset = std::min(2.0, startr - 0.01);
  const double a = 0.2, depth = 0.1, g = 9.81;
  const sdf::Aabb box{Eigen::Vector3d::Zero(), Eigen::Vector3d(5 * a, depth, 2 * a)};
  const double sp = std::cbrt(s.particle_volume()), r = s.particle_radius, start = startr * r;
  const int nx = static_cast<int>((a - start - r) / sp) + 1, ny = static_cast<int>((depth - 2 * start) / sp) + 1;
  sph::Positions x(static_cast<Eigen::Index>(nx) * ny * nx, 3);
  Eigen::Index q = 0;
  for (int k = 0; k < nx; ++k) for (int j = 0; j < ny; ++j) for (int i = 0; i < nx; ++i) x.row(q++) << start + i * sp, start + j * sp, start + k * sp;
  sph::Solver solver(s, box, {}, x, sph::Positions::Zero(x.rows(), 3));
  const double ts = std::sqrt(2 * g / a);
  std::vector<double> T{0.0}, Z{(x.col(0).maxCoeff() + r) / a};
  while (T.back() < 3.4) {
    solver.step_frame();
    std::vector<double> xs(solver.num_particles());
    for (std::size_t i = 0; i < xs.size(); ++i) xs[i] = solver.positions()(i, 0);
    std::sort(xs.begin(), xs.end());
    T.push_back(solver.time() * ts);
    Z.push_back((xs[static_cast<std::size_t>(0.995 * (xs.size() - 1))] + r) / a);
  }
  double worst = 0;
  std::printf("model %s start %.2f r, %ld particles, Z0 %.3f:", argv[1], startr, (long)x.rows(), Z[0]);
  for (auto [t, z] : ex) {
    auto it = std::lower_bound(T.begin(), T.end(), t); std::size_t i = it - T.begin();
    double w = (t - T[i - 1]) / (T[i] - T[i - 1]); double zz = Z[i - 1] + w * (Z[i] - Z[i - 1]);
    double dev = zz / z - 1; if (t <= 2.5) worst = std::max(worst, std::abs(dev));
    std::printf(" %+.1f", 100 * dev);
  }
  std::printf(" | worst T<=2.5 %.1f %%\n", 100 * worst);
}
