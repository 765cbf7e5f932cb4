// A copy of a trajectory whose first K + 1 frames carry random-walk noise of sigma m per frame
// (the training's noise model), to test whether a learned rollout's error comes from a clean start
// (results/models/README.md, "The released block's shape error": 1e-4 and 3e-4, seeds 1 and 2).
// Build as scripts/analysis/block_shape_error.cpp, then:
//   /tmp/noisy_start data/free_fall/rest.h5 /tmp/rest_noisy.h5 3e-4 1 1   # IN OUT SIGMA K SEED
//   build/surfsup rollout --model results/models/surfsup-v3.h5 --data /tmp/rest_noisy.h5 --steps 80 -o /tmp/ro.h5
#include <cstdio>
#include <cstdlib>
#include <random>
#include <vector>

#include "sph/trajectory.h"

int main(int argc, char** argv) {
  if (argc != 6) {
    std::fprintf(stderr, "usage: %s IN.h5 OUT.h5 SIGMA K SEED\n", argv[0]);
    return 2;
  }
  surfsup::sph::Trajectory t = surfsup::sph::read_trajectory(argv[1]);
  const double sigma = std::atof(argv[3]);
  const int K = std::atoi(argv[4]);
  std::mt19937_64 rng(std::strtoull(argv[5], nullptr, 10));
  std::normal_distribution<double> normal(0.0, sigma);
  const std::size_t n = t.positions.dims[1];
  std::vector<double> walk(n * 3, 0.0);
  for (int k = 0; k <= K && k < t.num_frames(); ++k)
    for (std::size_t i = 0; i < n * 3; ++i) {
      if (k > 0) walk[i] += normal(rng);
      t.positions.data[static_cast<std::size_t>(k) * n * 3 + i] += static_cast<float>(walk[i]);
    }
  surfsup::sph::write_trajectory(argv[2], t);
}
