// Dam break against Martin & Moyce (1952): a square column (a = 0.2 m, 2-D-like: 0.1 m deep
// between free-slip walls, r = 5 mm, about 4000 particles) collapses in a long box; the front
// position Z = x_front / a over T = t sqrt(2 g / a) must stay within 10 % of the experiment for
// T <= 2.5 (no time shift). Writes results/sph/dambreak.{png,csv,md}. Labelled slow (~15 s).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>

#include <fmt/format.h>

#include "core/atomic_path.h"
#include "io/plot.h"
#include "sph/dfsph.h"

namespace surfsup::sph {
namespace {

std::vector<std::pair<double, double>> read_martin_moyce() {
  std::ifstream f("../shared/data/martin_moyce_1952_square.csv");
  EXPECT_TRUE(f.good()) << "../shared/data/martin_moyce_1952_square.csv not found (run from the repository root)";
  std::vector<std::pair<double, double>> out;
  for (std::string line; std::getline(f, line);) {
    if (line.empty() || line[0] == '#' || line[0] == 'T') continue;
    std::istringstream ss(line);
    double t, z;
    char comma;
    if (ss >> t >> comma >> z) out.emplace_back(t, z);
  }
  return out;
}

TEST(DamBreak, FrontFollowsMartinMoyceWithinTenPercent) {
  const auto exp = read_martin_moyce();
  ASSERT_GE(exp.size(), 10u);
  SolverSettings s;
  s.particle_radius = 0.005;
  const double a = 0.2, depth = 0.1, g = 9.81;
  const sdf::Aabb box{Eigen::Vector3d::Zero(), Eigen::Vector3d(5 * a, depth, 2 * a)};
  // The column at rest density (lattice spacing V^(1/3)), its first layers where the walls hold a
  // settled column's (2.25 r: Dfsph.HydrostaticColumnSettles' lowest centre is 2.2 r), so that it
  // starts at rest on the floor as the experiment's does. (Started 3 r off, a radius above the
  // boundary's reach, it first falls onto the floor and the front lags: 10.4 %.)
  const double sp = std::cbrt(s.particle_volume()), r = s.particle_radius, start = 2.25 * r;
  const int nx = static_cast<int>((a - start - r) / sp) + 1, ny = static_cast<int>((depth - 2 * start) / sp) + 1;
  Positions x(static_cast<Eigen::Index>(nx) * ny * nx, 3);
  Eigen::Index q = 0;
  for (int k = 0; k < nx; ++k)
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i) x.row(q++) << start + i * sp, start + j * sp, start + k * sp;
  Solver solver(s, box, {}, x, Positions::Zero(x.rows(), 3));
  const double t_scale = std::sqrt(2 * g / a);
  std::vector<double> T{0.0}, Z{(x.col(0).maxCoeff() + r) / a};
  while (T.back() < 3.4) {
    ASSERT_EQ(solver.step_frame().status, RunStatus::kOk);
    std::vector<double> xs(static_cast<std::size_t>(solver.num_particles()));
    for (std::size_t i = 0; i < xs.size(); ++i) xs[i] = solver.positions()(static_cast<Eigen::Index>(i), 0);
    std::sort(xs.begin(), xs.end());
    // Front: the 99.5th percentile of x (ignores a few detached droplets) plus one radius.
    T.push_back(solver.time() * t_scale);
    Z.push_back((xs[static_cast<std::size_t>(0.995 * static_cast<double>(xs.size() - 1))] + r) / a);
  }
  auto z_at = [&](double t) {
    const auto it = std::lower_bound(T.begin(), T.end(), t);
    const std::size_t i = static_cast<std::size_t>(it - T.begin());
    const double w = (t - T[i - 1]) / (T[i] - T[i - 1]);
    return Z[i - 1] + w * (Z[i] - Z[i - 1]);
  };
  std::string table = "| T | Z experiment | Z surfsup | deviation |\n|---:|---:|---:|---:|\n";
  double worst = 0.0;
  std::vector<double> et, ez;
  for (const auto& [t, z] : exp) {
    et.push_back(t);
    ez.push_back(z);
    const double dev = z_at(t) / z - 1.0;
    table += fmt::format("| {:.2f} | {:.2f} | {:.3f} | {:+.1f} % |\n", t, z, z_at(t), 100 * dev);
    if (t <= 2.5) {
      worst = std::max(worst, std::abs(dev));
      EXPECT_LT(std::abs(dev), 0.10) << "at T = " << t;
    }
  }
  io::PlotOptions po;
  po.title = "Dam break: front position (Martin & Moyce 1952)";
  po.x_label = "T = t sqrt(2g/a)";
  po.y_label = "Z = x_front / a";
  io::write_png("results/sph/dambreak.png",
                io::line_plot({{"surfsup DFSPH", T, Z, {31, 119, 180}, true, false},
                               {"experiment", et, ez, {214, 39, 40}, false, true}},
                              po));
  std::string csv = "T,Z\n";
  for (std::size_t i = 0; i < T.size(); ++i) csv += fmt::format("{:.4f},{:.4f}\n", T[i], Z[i]);
  write_file_atomic("results/sph/dambreak.csv", csv);
  write_file_atomic("results/sph/dambreak.md",
                    fmt::format("# Dam break vs Martin & Moyce (1952)\n\nSquare column a = {} m, {} m deep, r = {} m, "
                                "{} particles, default DFSPH settings, no time shift. Largest deviation for "
                                "T <= 2.5: {:.1f} %.\n\nCommand: `ctest --test-dir build -R DamBreak -L slow`\n\n"
                                "![front position](dambreak.png)\n\n{}",
                                a, depth, r, x.rows(), 100 * worst, table));
}

}  // namespace
}  // namespace surfsup::sph
