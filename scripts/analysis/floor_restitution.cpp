// How the ground truth's floor sends back water that hits it (issue 22, the passive contact step's
// restitution; results/design/funnel_gradient_horizons.md): for every particle-frame k within R of
// the floor (z < R) moving into it faster than 1 m/s (frame differences, w_k = (z_k - z_(k-1)) / dt),
// the largest upward speed it has over the next 10 frames while still within R, over its approach
// speed: 0 when the floor stops it, 1 for an elastic bounce. "lone" particles have at most 3 fluid
// neighbours within R at frame k (no pressure from the water behind them to send them back).
// Build (after scripts/setup) and run from the repository root:
//   g++ -O2 -std=c++20 -I. -Ibuild/core/generated -I/usr/include/eigen3 -I/usr/include/hdf5/serial scripts/analysis/floor_restitution.cpp -o /tmp/floor_restitution build/sph/libsurfsup_sph.a build/sdf/libsurfsup_sdf.a build/io/libsurfsup_io.a build/ad/libsurfsup_ad.a build/core/libsurfsup_core.a -L/usr/lib/x86_64-linux-gnu/hdf5/serial -lhdf5 -lfmt -lpng -lz -ltomlplusplus -lglog -lceres -fopenmp
//   /tmp/floor_restitution data/drops/test [data/primshapes/train ...]
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <vector>

#include "sph/trajectory.h"

namespace {
constexpr double kR = 0.09;  // the models' radius (m)

double quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(q * static_cast<double>(v.size() - 1))];
}
void row(const char* set, const char* group, const std::vector<double>& r) {
  std::printf("| %s | %s | %zu | %.3f | %.3f | %.3f | %.3f | %.3f |\n", set, group, r.size(), quantile(r, 0.5), quantile(r, 0.9),
              quantile(r, 0.99), r.empty() ? 0.0 : *std::max_element(r.begin(), r.end()),
              r.empty() ? 0.0 : double(std::count_if(r.begin(), r.end(), [](double x) { return x > 0.5; })) / double(r.size()));
}
}  // namespace

int main(int argc, char** argv) {
  std::printf("| set | particles | approaches | median | 90 %% | 99 %% | largest | share > 0.5 |\n|---|---|---:|---:|---:|---:|---:|---:|\n");
  for (int a = 1; a < argc; ++a) {
    std::vector<std::filesystem::path> files;
    for (const auto& e : std::filesystem::directory_iterator(argv[a]))
      if (e.path().extension() == ".h5") files.push_back(e.path());
    std::sort(files.begin(), files.end());
    std::vector<double> all, lone;
    for (const auto& f : files) {
      const surfsup::sph::Trajectory t = surfsup::sph::read_trajectory(f);
      const double dt = t.settings.frame_dt;
      const std::size_t frames = t.positions.dims[0], n = t.positions.dims[1];
      const float* x = t.positions.data.data();
      auto at = [&](std::size_t k, std::size_t i, int c) { return double(x[(k * n + i) * 3 + c]); };
      for (std::size_t k = 1; k + 1 < frames; ++k)
        for (std::size_t i = 0; i < n; ++i) {
          if (at(k, i, 2) >= kR) continue;
          const double w = (at(k, i, 2) - at(k - 1, i, 2)) / dt;
          if (w > -1.0) continue;
          double up = 0.0;
          for (std::size_t j = k + 1; j < std::min(frames, k + 11) && at(j, i, 2) < kR; ++j)
            up = std::max(up, (at(j, i, 2) - at(j - 1, i, 2)) / dt);
          int neighbours = 0;
          for (std::size_t m = 0; m < n && neighbours <= 3; ++m) {
            if (m == i) continue;
            double d2 = 0.0;
            for (int c = 0; c < 3; ++c) d2 += (at(k, m, c) - at(k, i, c)) * (at(k, m, c) - at(k, i, c));
            neighbours += d2 < kR * kR;
          }
          all.push_back(up / -w);
          if (neighbours <= 3) lone.push_back(up / -w);
        }
    }
    row(argv[a], "all", all);
    row(argv[a], "lone (<= 3 neighbours)", lone);
  }
}
