#pragma once
// SerialEigenGemm: Eigen's GEMMs on one thread for the guard's lifetime (a scope of rollout or
// adjoint steps), while the OpenMP loops over edges, nodes and particles keep every thread.
//
// Why, measured (results/bench/rollout_threads.md): on the design problems' small graphs (130-700
// nodes, L = 64) Eigen's threaded GEMM is far slower than a serial one. A 200-step funnel
// evaluation (its forward rollout with threaded GEMMs, its adjoint with serial ones) took 8.2 s
// on 2 threads against 0.9 s on one, 56 % of the time in libgomp; with the guard 1.0 s. The
// cause inside the runtime is not established (OMP_WAIT_POLICY=passive: 1.5 s, active: 16.6 s).
// On a dense 2197-particle block alone, Eigen's threading saves 17 % of a step (51 -> 42 ms),
// which the guard gives up.
// Inside an active OpenMP parallel region Eigen does not thread its GEMMs, and the setting is
// global: the guard then does nothing (two samples' guards would race on it).
#include <omp.h>

#include <Eigen/Core>

namespace surfsup::model {

class SerialEigenGemm {
 public:
  SerialEigenGemm() : active_(!omp_in_parallel()), previous_(Eigen::nbThreads()) {
    if (active_) Eigen::setNbThreads(1);
  }
  ~SerialEigenGemm() {
    // 0 restores Eigen's default (follow omp_get_max_threads) when that is what was in effect.
    if (active_) Eigen::setNbThreads(previous_ == omp_get_max_threads() ? 0 : previous_);
  }
  SerialEigenGemm(const SerialEigenGemm&) = delete;
  SerialEigenGemm& operator=(const SerialEigenGemm&) = delete;

 private:
  bool active_;
  int previous_;
};

}  // namespace surfsup::model
