#pragma once
// Ipopt backend (coinor-libipopt 3.11, TNLP interface), interior point with a limited-memory
// (L-BFGS) Hessian: bounds, linear constraints (g = A x in [b, inf)) and rollout constraints
// (c(x) in (-inf, 0]), Jacobians dense.
//
// eval_f asks the Objective for value and gradient together, so Ipopt's eval_grad_f at the same
// point is a cache hit (the adjoint is paid at trial points that the line search rejects; a
// rollout without the adjoint would be paid twice at every accepted one).
// Options ([optimizer.options]) are Ipopt's own: every key is looked up in Ipopt's registry of
// options and checked against its type and valid range or values (Error naming the key and
// Ipopt's description otherwise). Defaults set here: hessian_approximation = limited-memory,
// print_level = 0, sb = yes, tol = 1e-6; ./ipopt.opt is never read.
// Failed evaluations under backtrack: eval_f returns false and Ipopt cuts the step (at the start
// point Ipopt gives up: status kFailed). Exceptions are kept and reported (design/optimizer.h).
#include <memory>

#include "design/optimizer.h"

namespace surfsup::design {

class IpoptOptimizer final : public Optimizer {
 public:
  // Validates the options with Ipopt's registry. Throws Error.
  explicit IpoptOptimizer(const OptimizerSpec& spec);
  ~IpoptOptimizer() override;
  std::string name() const override { return "ipopt"; }
  OptimizeResult minimize(Objective& objective, const Eigen::VectorXd& x0) override;

 private:
  std::vector<OptionValue> options_;
};

}  // namespace surfsup::design
