#include "design/time_estimate.h"

#include <fmt/format.h>

#include "core/error.h"

namespace surfsup::design {

std::string RunEstimate::describe() const {
  std::string s = fmt::format("about {:.3g} s per evaluation with its gradient ({:.3g} ms per model step at the start, "
                              "{:.4g} rollouts)",
                              evaluation_seconds, 1e3 * step_seconds, rollouts);
  if (run_seconds > 0) s += fmt::format("; up to {:.3g} s for the evaluation limit", run_seconds);
  return s;
}

RunEstimate estimate_run(const Problem& problem, RolloutEvaluator<float>& evaluator, const Eigen::VectorXd& theta0) {
  RunEstimate e;
  e.step_seconds = evaluator.step_seconds(theta0);
  const double copies = problem.scene.ensemble;
  const double per_copy = problem.optimizer.gradient == OptimizerSpec::Gradient::kDifferences
                              ? 1.0 + 2.0 * evaluator.space().dim()
                              : (1.0 + evaluator.num_constraints()) * kAdjointPerForward;
  e.rollouts = copies * per_copy;
  e.evaluation_seconds = e.rollouts * problem.scene.steps * e.step_seconds;
  if (problem.optimizer.max_evaluations > 0) e.run_seconds = e.evaluation_seconds * problem.optimizer.max_evaluations;
  return e;
}

void check_run_time(const Problem& problem, const RunEstimate& e) {
  const double limit = problem.optimizer.max_seconds;
  if (limit > 0 && e.evaluation_seconds > limit)
    fail("{}: one evaluation with its gradient needs about {:.3g} s ({:.3g} ms per model step at the start x {} steps x "
         "{:.4g} rollouts), more than the problem's max_seconds = {:g}: the run would pass its time limit before its "
         "first check (limits are checked between evaluations). Shorten the rollout or the ensemble, or raise "
         "max_seconds",
         problem.file, e.evaluation_seconds, 1e3 * e.step_seconds, problem.scene.steps, e.rollouts, limit);
}

}  // namespace surfsup::design
