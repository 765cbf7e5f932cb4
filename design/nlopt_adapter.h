#pragma once
// NLopt backend (libnlopt, C API): LD_MMA, LD_CCSAQ, LD_SLSQP (gradient-based, inequality
// constraints), LD_LBFGS (bounds only), LN_COBYLA (derivative-free, constraints) and LN_BOBYQA
// (derivative-free, bounds only) as references.
//
// Constraints: the linear ones (A x >= b) and the rollout ones (c(x) <= 0) go in as one NLopt
// inequality m-constraint, b - A x <= 0 and c(x) <= 0, tolerance `constraint_tol`. A problem with
// constraints and a bounds-only algorithm is an error at construction.
// Options ([optimizer.options]): ftol_rel, ftol_abs, xtol_rel (default 1e-4), xtol_abs, stopval,
// initial_step (x units, derivative-free), constraint_tol (default 1e-8), vector_storage
// (LD_LBFGS, LD_SLSQP history); MMA/CCSAQ also inner_maxeval, dual_ftol_rel, dual_xtol_rel,
// dual_maxeval, verbosity (NLopt's own set_param names, which NLopt itself does not check). Any
// other key, or a value of the wrong type or range, is an Error naming it.
// Failed evaluations: NLopt cannot be told a point failed, so backtrack acts as penalty
// (design/objective.h). Exceptions in callbacks are kept and reported (design/optimizer.h).
#include <memory>

#include "design/optimizer.h"

namespace surfsup::design {

class NloptOptimizer final : public Optimizer {
 public:
  // Validates algorithm and options against the problem's constraint counts. Throws Error.
  NloptOptimizer(const OptimizerSpec& spec, int num_linear, int num_rollout_rows);
  ~NloptOptimizer() override;
  std::string name() const override;
  OptimizeResult minimize(Objective& objective, const Eigen::VectorXd& x0) override;

  // The algorithms this adapter offers.
  static std::vector<std::string> algorithms();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace surfsup::design
