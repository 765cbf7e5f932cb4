#pragma once
// Objective: the one function every optimiser backend calls (DESIGN.md, design/).
//
// Physics sits behind Evaluator: theta (the free parameters, physical units) -> J(theta) in the
// problem's own sense, dJ/dtheta, and the rollout constraint quantities g_j(theta) with their
// gradients. The shipped evaluator runs the learned rollout and its adjoint (design/rollout_evaluator.h);
// tests plug in analytic ones, so no model is needed to test the optimisers.
//
// The Objective turns that into the minimisation problem the adapters hand to their backends:
//   minimise f(x) = -J or J (sense)      x = theta / scale (DesignSpace)
//   subject to   x_lower <= x <= x_upper
//                A x >= b                 (linear constraints, design/design_space.h)
//                c_j(x) <= 0              (rollout constraints: lower - g_j and/or g_j - upper)
// evaluate(x, gradient) caches the last point: asking again at the same x (to 4 ulps; Ipopt and Ceres ask
// for value and gradient separately; constraints after the objective) costs nothing, and asking
// for the gradient where only the value was computed reruns with the adjoint.
//
// Failed evaluations (the evaluator's status is not kOk: NaN, divergence, an invalid shape) follow
// the FailurePolicy and are recorded in the history either way:
//   backtrack  Point::ok = false; the adapter reports a failed evaluation the backend's own way
//              (Ipopt: eval_f returns false and it cuts the step; Ceres: Evaluate returns false and
//              the line search shrinks the step). NLopt has no such notion: there, as penalty.
//   penalty    Point::ok = true with f = (largest f seen so far) + max(1, |that f|) (1 if none yet)
//              and a zero gradient: the point looks worse than anything seen, and the backend
//              retreats from it.
//   abort      evaluate throws EvaluationAborted; the run ends with status "aborted".
// Limits (max_evaluations, max_seconds) and stop requests (Ctrl-C, a progress callback returning
// false, request_stop()) are checked before each new evaluation: evaluate then throws
// StopRequested, which adapters catch at the backend's edge and turn into a clean stop.
//
// Resume: replay(records) queues the evaluations of an earlier run. While the optimiser asks for
// exactly (bitwise) the next queued x, the recorded result is returned without simulating; the
// backends are deterministic, so a resumed run retraces the interrupted one and then continues.
#include <atomic>
#include <chrono>
#include <deque>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "design/design_space.h"
#include "design/problem.h"

namespace surfsup::design {

enum class EvalStatus { kOk, kNonFinite, kDiverged, kInvalidShape, kError };
const char* to_string(EvalStatus s);
EvalStatus parse_eval_status(const std::string& s);  // Error on an unknown name

struct EvaluatorResult {
  EvalStatus status = EvalStatus::kOk;
  std::string message;
  double value = 0.0;               // J (the problem's sense)
  Eigen::VectorXd grad;             // dJ/dtheta (dim), when asked for
  Eigen::VectorXd constraints;      // g_j (num_constraints)
  Eigen::MatrixXd constraint_grad;  // dg_j/dtheta (num_constraints x dim), when asked for
};

class Evaluator {
 public:
  virtual ~Evaluator() = default;
  virtual int num_constraints() const = 0;
  // J, g and (if `gradient`) their gradients at theta. Numerical failures are statuses; an
  // exception is a bug or bad input and propagates (adapters keep it and report it).
  virtual EvaluatorResult evaluate(const Eigen::VectorXd& theta, bool gradient) = 0;
};

// The bounds of the rollout constraints, in Evaluator order.
struct ConstraintBounds {
  std::optional<double> lower, upper;
  std::string label;
};

struct EvaluationRecord {
  int index = 0;
  Eigen::VectorXd x, theta;
  double J = 0.0;  // the evaluator's value (NaN if failed)
  double f = 0.0;  // what the optimiser saw
  Eigen::VectorXd grad_x;        // df/dx (empty if not computed)
  Eigen::VectorXd grad_theta;    // dJ/dtheta (empty if not computed)
  Eigen::VectorXd constraints;   // g_j as the evaluator gave them
  Eigen::MatrixXd constraint_grad;  // dg_j/dtheta (empty if not computed)
  EvalStatus status = EvalStatus::kOk;
  std::string message;
  bool gradient = false;
  bool penalised = false;
  bool replayed = false;
  double seconds = 0.0;  // of this evaluation
  double elapsed = 0.0;  // since the Objective was made
};

struct ObjectiveOptions {
  Sense sense = Sense::kMaximize;
  FailurePolicy on_failure = FailurePolicy::kBacktrack;
  int max_evaluations = 0;  // 0: none (replayed ones count)
  double max_seconds = 0.0;  // 0: none
  const std::atomic<bool>* interrupt = nullptr;  // e.g. set by SIGINT
};

class StopRequested : public std::exception {
 public:
  explicit StopRequested(std::string why) : why_(std::move(why)) {}
  const char* what() const noexcept override { return why_.c_str(); }

 private:
  std::string why_;
};

class EvaluationAborted : public std::exception {
 public:
  explicit EvaluationAborted(std::string why) : why_(std::move(why)) {}
  const char* what() const noexcept override { return why_.c_str(); }

 private:
  std::string why_;
};

class Objective {
 public:
  struct Point {
    bool ok = true;
    double f = 0.0;
    Eigen::VectorXd grad;            // df/dx (if asked for)
    Eigen::VectorXd c;               // c_j(x) <= 0 form
    Eigen::MatrixXd c_grad;          // dc_j/dx
  };

  // `space` and `evaluator` must outlive the Objective.
  Objective(const DesignSpace& space, Evaluator& evaluator, std::vector<ConstraintBounds> constraints,
            ObjectiveOptions options);

  const DesignSpace& space() const { return space_; }
  const ObjectiveOptions& options() const { return options_; }
  int dim() const { return space_.dim(); }
  // Rows of the c(x) <= 0 form (one per finite bound of each rollout constraint).
  int num_inequalities() const { return static_cast<int>(rows_.size()); }
  const std::vector<std::string>& inequality_labels() const { return row_labels_; }

  // See the header comment. The returned reference stays valid until the next call.
  const Point& evaluate(const Eigen::VectorXd& x, bool gradient);

  // Called after every new evaluation; returning false requests a stop.
  void set_callback(std::function<bool(const EvaluationRecord&)> cb) { callback_ = std::move(cb); }
  void request_stop(std::string why = "stop requested") { stop_reason_ = std::move(why); }
  void replay(std::vector<EvaluationRecord> records);
  int replays_pending() const { return static_cast<int>(replay_.size()); }

  const std::vector<EvaluationRecord>& history() const { return history_; }
  int evaluations() const { return static_cast<int>(history_.size()); }
  // The best successful evaluation satisfying the linear constraints and bounds (within tol, in
  // theta units) and the rollout constraints (within tol relative to max(1, |bound|)), if any.
  std::optional<EvaluationRecord> best(double tol = 1e-6) const;
  double elapsed_seconds() const;

 private:
  struct Row {
    int constraint;
    double sign;   // c = sign * (g - bound)
    double bound;
  };
  void check_stop() const;
  // The optimiser's view of a recorded evaluation (penalty applied as recorded).
  Point to_point(const EvaluationRecord& r) const;

  const DesignSpace& space_;
  Evaluator& evaluator_;
  std::vector<ConstraintBounds> bounds_;
  ObjectiveOptions options_;
  std::vector<Row> rows_;
  std::vector<std::string> row_labels_;
  std::function<bool(const EvaluationRecord&)> callback_;
  std::string stop_reason_;
  std::deque<EvaluationRecord> replay_;
  std::vector<EvaluationRecord> history_;
  std::chrono::steady_clock::time_point start_;

  bool cached_ = false;
  bool cached_grad_ = false;
  Eigen::VectorXd cached_x_;
  Point cached_point_;
};

}  // namespace surfsup::design
