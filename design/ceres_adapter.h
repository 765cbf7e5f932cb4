#pragma once
// Ceres backend: ceres::GradientProblemSolver (line search, L-BFGS) on an unconstrained
// reparametrisation of the box, x = lo + (hi - lo) (1 + sin z) / 2 per coordinate (z free), so
// every iterate is inside the bounds and a bound can be reached exactly (sin z = +-1). The start
// is nudged 1e-3 of the range inside the box, where the map's slope would vanish.
// Linear and rollout constraints enter as an exterior quadratic penalty
//   f + (penalty / 2) sum_j max(0, violation_j)^2        (x units; violation b - A x, c(x)),
// so the result satisfies them only to O(|grad f| / penalty): Ceres has no constrained
// first-order solver. Options ([optimizer.options]): max_iterations (default 100),
// function_tolerance, gradient_tolerance, parameter_tolerance, max_lbfgs_rank,
// line_search_type ("wolfe" | "armijo"), penalty (default 1e6), progress (bool: Ceres' own
// per-iteration log). Other keys and wrong types are Errors naming them.
// Failed evaluations under backtrack: Evaluate returns false and the line search shrinks the step
// (at the start point Ceres stops: kFailed). Exceptions are kept and reported (design/optimizer.h).
#include "design/optimizer.h"

namespace surfsup::design {

class CeresOptimizer final : public Optimizer {
 public:
  explicit CeresOptimizer(const OptimizerSpec& spec);
  std::string name() const override { return "ceres lbfgs"; }
  OptimizeResult minimize(Objective& objective, const Eigen::VectorXd& x0) override;

 private:
  int max_iterations_ = 100;
  double function_tolerance_ = 1e-8, gradient_tolerance_ = 1e-10, parameter_tolerance_ = 1e-8;
  int max_lbfgs_rank_ = 20;
  std::string line_search_ = "wolfe";
  double penalty_ = 1e6;
  bool progress_ = false;
};

}  // namespace surfsup::design
