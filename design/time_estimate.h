#pragma once
// Time limits before work (issue "Reliability"): how long one evaluation of a design problem will
// take, estimated from one measured model step, and the refusal of a run that could not finish a
// single evaluation within its own max_seconds.
//
// One evaluation with its gradient runs, per ensemble copy, either
//   adjoint:      (1 + constraints) adjoint rollouts, each about kAdjointPerForward forward rollouts
//   differences:  1 + 2 dim forward rollouts (design/difference_gradient.h)
// of `steps` model steps. The step is timed at the start design from the initial state
// (RolloutEvaluator::step_seconds), where the water is a lattice; a step after landing, with more
// neighbours, can take longer, so the figures are estimates ("about"), not bounds.
#include <string>

#include <Eigen/Core>

#include "design/problem.h"
#include "design/rollout_evaluator.h"

namespace surfsup::design {

// An adjoint rollout's cost in forward rollouts: its forward pass storing states and its reverse
// pass (results/bench/adjoint.md: adjoint total / forward 3.5-4.3 at L = 64, M = 5).
inline constexpr double kAdjointPerForward = 4.3;

struct RunEstimate {
  double step_seconds = 0.0;        // one model step, measured
  double rollouts = 0.0;            // forward-rollout equivalents per evaluation with its gradient
  double evaluation_seconds = 0.0;  // one evaluation with its gradient
  double run_seconds = 0.0;         // max_evaluations of them (0 if unbounded)
  std::string describe() const;     // "about 1.4 s per evaluation (...); up to 56 s for 40 evaluations"
};

RunEstimate estimate_run(const Problem& problem, RolloutEvaluator<float>& evaluator, const Eigen::VectorXd& theta0);

// Throws Error naming the problem file when max_seconds > 0 and one evaluation's estimate
// exceeds it: the run would spend that long before its first limit check.
void check_run_time(const Problem& problem, const RunEstimate& estimate);

}  // namespace surfsup::design
