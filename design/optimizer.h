#pragma once
// Optimizer: the interface of the backend adapters (design/nlopt_adapter.h, ipopt_adapter.h,
// ceres_adapter.h). Each adapter is its own CMake target, so a missing package disables one
// backend, not the design module; design/optimizers.h builds the ones compiled in by name.
//
// Contract: minimize(objective, x0) minimises objective.evaluate over the box
// [x_lower, x_upper] with the linear constraints A x >= b and the rollout constraints c(x) <= 0
// (design/objective.h), starting at x0 (feasible for bounds and linear constraints). It never
// throws for what happens inside the backend: StopRequested ends the run with kStopped,
// EvaluationAborted with kAborted, any other exception raised in a callback is kept
// (std::exception_ptr) and reported as kFailed with its message, never lost as a generic
// backend failure. Construction validates the options (Error naming file, key and reason).
#include <string>

#include <Eigen/Core>

#include "design/objective.h"
#include "design/problem.h"

namespace surfsup::design {

enum class OptimizeStatus { kConverged, kStopped, kAborted, kFailed };
const char* to_string(OptimizeStatus s);

struct OptimizeResult {
  OptimizeStatus status = OptimizeStatus::kFailed;
  std::string message;       // the backend's own return code / reason, or the kept exception's text
  Eigen::VectorXd x_final;   // where the backend ended (x units)
  int iterations = 0;        // backend iterations where it counts them (0 otherwise)
};

class Optimizer {
 public:
  virtual ~Optimizer() = default;
  virtual std::string name() const = 0;  // e.g. "nlopt LD_MMA"
  virtual OptimizeResult minimize(Objective& objective, const Eigen::VectorXd& x0) = 0;
};

// Turns an exception caught at a backend's edge into a result (see the contract above).
OptimizeResult result_from_exception(const std::exception_ptr& e, const Eigen::VectorXd& x);

}  // namespace surfsup::design
