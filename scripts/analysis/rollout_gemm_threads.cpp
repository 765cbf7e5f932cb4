// Time per model step of a lattice block (no surface, the shipped model) with Eigen's GEMMs on 1
// or 2 threads (OpenMP loops on OMP_NUM_THREADS either way), by block size: the table of
// results/bench/rollout_threads.md. Build as the other programs here (g++ -O3 -march=native ...
// against build/'s static libraries, see results/bench/rollout_threads.md), run from the
// repository root: OMP_NUM_THREADS=2 ./rollout_gemm_threads
#include <chrono>
#include <cstdio>
#include <omp.h>
#include <Eigen/Core>
#include "model/checkpoint.h"
#include "model/rollout.h"
#include "model/simulator.h"
using namespace surfsup;
int main() {
  auto m = model::load_model("results/models/surfsup-v3.h5");
  for (int side : {5, 7, 9, 11, 13}) {
    model::Positions p(side * side * side, 3);
    int k = 0;
    for (int i = 0; i < side; ++i) for (int j = 0; j < side; ++j) for (int l = 0; l < side; ++l)
      p.row(k++) << 0.5 + 0.05 * (i - side / 2.0), 0.5 + 0.05 * (j - side / 2.0), 1.0 + 0.05 * l;
    model::Positions v = model::Positions::Zero(p.rows(), 3);
    for (int gemm : {1, 2}) {
      Eigen::setNbThreads(gemm);
      model::Simulator<float> sim(m, nullptr);
      auto hist = model::history_from_velocity(p, v, m.config().features.num_velocities);
      model::Positions next;
      sim.step(hist, next);  // warm
      const auto t0 = std::chrono::steady_clock::now();
      const int steps = 20;
      for (int s = 0; s < steps; ++s) sim.step(hist, next);
      const double ms = 1e3 * std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() / steps;
      std::printf("nodes %5d edges %7d gemm threads %d: %.2f ms/step\n", (int)p.rows(), sim.last_counts().edges, gemm, ms);
    }
  }
}
