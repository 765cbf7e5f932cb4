// Where a learned rollout of a free block goes wrong: its centre of mass against the truth's, the
// rest of the error (each particle's offset from its block's centre, against the truth's), the
// block's extent per axis, and the relative acceleration field of each frame with its linear
// strain part (results/models/README.md, "The released block's shape error"). Particles are
// matched by index (a rollout keeps the truth's order).
// Build (after scripts/setup) and run from the repository root:
//   g++ -O2 -std=c++20 -I. -Ibuild/core/generated -I/usr/include/eigen3 -I/usr/include/hdf5/serial scripts/analysis/block_shape_error.cpp -o /tmp/block_shape_error build/sph/libsurfsup_sph.a build/sdf/libsurfsup_sdf.a build/io/libsurfsup_io.a build/ad/libsurfsup_ad.a build/core/libsurfsup_core.a -L/usr/lib/x86_64-linux-gnu/hdf5/serial -lhdf5 -lfmt -lpng -lz -ltomlplusplus -lglog -lceres -fopenmp
//   build/surfsup rollout --model results/models/surfsup-v3.h5 --data data/free_fall/rest.h5 --steps 80 -o /tmp/ro.h5
//   /tmp/block_shape_error /tmp/ro.h5 data/free_fall/rest.h5
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>

#include "sph/trajectory.h"

namespace {

using Vec = std::array<double, 3>;

struct Frame {
  const float* x;
  std::size_t n;
  double at(std::size_t i, int c) const { return x[i * 3 + c]; }
  Vec centre() const {
    Vec m{0, 0, 0};
    for (std::size_t i = 0; i < n; ++i)
      for (int c = 0; c < 3; ++c) m[c] += at(i, c) / double(n);
    return m;
  }
};

Frame frame(const surfsup::sph::Trajectory& t, std::size_t k) {
  const std::size_t n = t.positions.dims[1];
  return {t.positions.data.data() + k * n * 3, n};
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: %s ROLLOUT.h5 TRUTH.h5\n", argv[0]);
    return 2;
  }
  const auto p = surfsup::sph::read_trajectory(argv[1]);
  const auto t = surfsup::sph::read_trajectory(argv[2]);
  const std::size_t n = p.positions.dims[1];
  if (t.positions.dims[1] != n) {
    std::fprintf(stderr, "%s has %zu particles, %s %zu\n", argv[1], n, argv[2], std::size_t(t.positions.dims[1]));
    return 1;
  }
  const std::size_t frames = std::min(p.positions.dims[0], t.positions.dims[0]);
  const double g = 9.81 * p.settings.frame_dt * p.settings.frame_dt;  // m per frame^2

  std::printf("| frame | centre of mass error (m) | rms error (m) | rms about the centres (m) | extent x, y, z (m; truth) |\n|---:|---:|---:|---:|---|\n");
  for (std::size_t k = 0; k < frames; k += 10) {
    const Frame a = frame(p, k), b = frame(t, k);
    const Vec ca = a.centre(), cb = b.centre();
    double e2 = 0, s2 = 0;
    Vec va{0, 0, 0}, vb{0, 0, 0};
    for (std::size_t i = 0; i < n; ++i)
      for (int c = 0; c < 3; ++c) {
        const double da = a.at(i, c) - ca[c], db = b.at(i, c) - cb[c];
        e2 += (a.at(i, c) - b.at(i, c)) * (a.at(i, c) - b.at(i, c)) / double(n);
        s2 += (da - db) * (da - db) / double(n);
        va[c] += da * da / double(n);
        vb[c] += db * db / double(n);
      }
    const double com = std::hypot(ca[0] - cb[0], ca[1] - cb[1], ca[2] - cb[2]);
    std::printf("| %zu | %.4f | %.4f | %.4f | %.4f, %.4f, %.4f (%.4f, %.4f, %.4f) |\n", k, com, std::sqrt(e2), std::sqrt(s2),
                std::sqrt(va[0]), std::sqrt(va[1]), std::sqrt(va[2]), std::sqrt(vb[0]), std::sqrt(vb[1]), std::sqrt(vb[2]));
  }

  // Relative accelerations a_i - mean(a) from second differences of the rollout, and their least-squares
  // fit a_c = beta_c (x_c - centre_c) per axis, written as the relative acceleration 0.1 m from the centre.
  std::printf("\n| frame | centre's fall (g) | relative acceleration rms (g) | strain part per 0.1 m: x, y, z (g) |\n|---:|---:|---:|---|\n");
  for (std::size_t k = 1; k + 1 < frames; k += (k < 6 ? 1 : 10)) {
    const Frame f0 = frame(p, k - 1), f1 = frame(p, k), f2 = frame(p, k + 1);
    const Vec c = f1.centre();
    auto acc = [&](std::size_t i, int d) { return f2.at(i, d) - 2 * f1.at(i, d) + f0.at(i, d); };
    Vec mean{0, 0, 0};
    for (std::size_t i = 0; i < n; ++i)
      for (int d = 0; d < 3; ++d) mean[d] += acc(i, d) / double(n);
    double rms = 0;
    Vec beta{0, 0, 0};
    for (int d = 0; d < 3; ++d) {
      double sxy = 0, sxx = 0;
      for (std::size_t i = 0; i < n; ++i) {
        const double x = f1.at(i, d) - c[d], r = acc(i, d) - mean[d];
        sxy += x * r;
        sxx += x * x;
        rms += r * r / double(n);
      }
      beta[d] = sxx > 0 ? sxy / sxx : 0.0;
    }
    std::printf("| %zu | %.4f | %.4f | %+.4f, %+.4f, %+.4f |\n", k, -mean[2] / g, std::sqrt(rms) / g, beta[0] * 0.1 / g,
                beta[1] * 0.1 / g, beta[2] * 0.1 / g);
  }
}
