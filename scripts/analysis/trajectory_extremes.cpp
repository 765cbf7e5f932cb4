// Push-out corrections, share of particle-frames faster than 8 m/s (frame differences) and the
// fastest particle-frame over every trajectory of a dataset split (results/sph/datasets.md).
// Build (after scripts/setup) and run from the repository root:
//   g++ -O2 -std=c++20 -I. -Ibuild/core/generated -I/usr/include/eigen3 -I/usr/include/hdf5/serial scripts/analysis/trajectory_extremes.cpp -o /tmp/extremes build/sph/libsurfsup_sph.a build/sdf/libsurfsup_sdf.a build/io/libsurfsup_io.a build/ad/libsurfsup_ad.a build/core/libsurfsup_core.a -L/usr/lib/x86_64-linux-gnu/hdf5/serial -lhdf5 -lfmt -lpng -lz -ltomlplusplus -lglog -lceres -fopenmp
//   /tmp/extremes data/primshapes/test [data/drops/test ...]
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <vector>

#include "sph/trajectory.h"

int main(int argc, char** argv) {
  for (int a = 1; a < argc; ++a) {
    std::vector<std::filesystem::path> files;
    for (const auto& e : std::filesystem::directory_iterator(argv[a]))
      if (e.path().extension() == ".h5") files.push_back(e.path());
    std::sort(files.begin(), files.end());
    long long pushed = 0, fast = 0, total = 0;
    double fastest = 0.0;
    for (const auto& f : files) {
      const surfsup::sph::Trajectory t = surfsup::sph::read_trajectory(f);
      for (int p : t.pushed_out) pushed += p;
      const double dt = t.settings.frame_dt;
      const std::size_t n = t.positions.dims[1];
      const float* x = t.positions.data.data();
      for (std::size_t k = 1; k < t.positions.dims[0]; ++k)
        for (std::size_t i = 0; i < n; ++i) {
          double s2 = 0.0;
          for (std::size_t c = 0; c < 3; ++c) {
            const double d = double(x[(k * n + i) * 3 + c]) - double(x[((k - 1) * n + i) * 3 + c]);
            s2 += d * d;
          }
          const double v = std::sqrt(s2) / dt;
          fast += v > 8.0;
          ++total;
          fastest = std::max(fastest, v);
        }
    }
    std::printf("| %s | %zu | %lld | %.1e | %.1f m/s |\n", argv[a], files.size(), pushed, total ? double(fast) / total : 0.0, fastest);
  }
}
