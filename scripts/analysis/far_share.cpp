// What share of the multi-step loss rollout_near_one_step keeps (model/training.h): over samples
// drawn as the trainer draws them (a scene uniformly, its frame t uniformly in [K, frames - 1 - S]),
// the share of particles that the truth keeps farther than alpha = R from every solid (F > R and R
// from every container wall) over the frames t .. t + S, and the share of samples with at least
// one such particle (twenty-ninth session, results/models/README.md).
// Build (after scripts/setup) and run from the repository root:
//   g++ -O3 -march=native -DNDEBUG -std=c++20 -fopenmp -I. -Ibuild/core/generated -I/usr/include/eigen3 -I/usr/include/hdf5/serial scripts/analysis/far_share.cpp apps/training_data.cpp -o /tmp/far_share build/model/libsurfsup_model.a build/sph/libsurfsup_sph.a build/sdf/libsurfsup_sdf.a build/io/libsurfsup_io.a build/ad/libsurfsup_ad.a build/core/libsurfsup_core.a -L/usr/lib/x86_64-linux-gnu/hdf5/serial -lhdf5 -lfmt -lpng -lz -ltomlplusplus -lglog -lceres -lmpi
//   /tmp/far_share results/models/surfsup-v3.h5 data/primshapes 5 2000
#include <cstdio>
#include <cstdlib>
#include <random>

#include "apps/training_data.h"
#include "model/checkpoint.h"
#include "model/free_flight.h"

int main(int argc, char** argv) {
  using namespace surfsup;
  if (argc != 5) {
    std::fprintf(stderr, "usage: far_share MODEL.h5 DATASET_DIR STEPS SAMPLES\n");
    return 2;
  }
  const model::Model<float> m = model::load_model(argv[1]);
  const auto& f = m.config().features;
  const int S = std::atoi(argv[3]), samples = std::atoi(argv[4]), K = f.num_velocities;
  const double R = f.radius;
  const auto index = apps::read_dataset_index(argv[2]);
  const auto scenes = apps::load_split(index, "train", -1, 0);
  std::mt19937_64 rng(1);
  double far = 0, particles = 0;
  int with_far = 0;
  Eigen::VectorXd F;
  for (int k = 0; k < samples; ++k) {
    const auto& sc = *scenes[std::uniform_int_distribution<std::size_t>(0, scenes.size() - 1)(rng)];
    const int frames = static_cast<int>(sc.positions.dims[0]);
    const auto n = static_cast<Eigen::Index>(sc.positions.dims[1]);
    const int t = std::uniform_int_distribution<int>(K, frames - 1 - S)(rng);
    std::vector<char> near(static_cast<std::size_t>(n), 0);
    model::Positions x(n, 3);
    for (int s = 0; s <= S; ++s) {
      for (Eigen::Index i = 0; i < n; ++i)
        for (int d = 0; d < 3; ++d)
          x(i, d) = sc.positions.data[((static_cast<std::size_t>(t + s) * n) + static_cast<std::size_t>(i)) * 3 + d];
      sc.surface->values(x, F);
      for (Eigen::Index i = 0; i < n; ++i)
        if (model::near_a_solid(F[i], x.row(i).transpose(), f.container_lo, f.container_hi, R))
          near[static_cast<std::size_t>(i)] = 1;
    }
    int count = 0;
    for (char c : near) count += c ? 0 : 1;
    far += count;
    particles += static_cast<double>(n);
    with_far += count > 0;
  }
  std::printf("S = %d, %d samples of %zu train scenes: far particles %.1f %% of particle-samples; samples with one %.1f %%\n",
              S, samples, scenes.size(), 100 * far / particles, 100.0 * with_far / samples);
}
