#include "design/objective.h"

#include <cmath>
#include <limits>

#include <fmt/format.h>

#include "core/error.h"

namespace surfsup::design {

const char* to_string(EvalStatus s) {
  switch (s) {
    case EvalStatus::kOk: return "ok";
    case EvalStatus::kNonFinite: return "non_finite";
    case EvalStatus::kDiverged: return "diverged";
    case EvalStatus::kInvalidShape: return "invalid_shape";
    case EvalStatus::kError: return "error";
  }
  return "?";
}

EvalStatus parse_eval_status(const std::string& s) {
  for (EvalStatus e : {EvalStatus::kOk, EvalStatus::kNonFinite, EvalStatus::kDiverged, EvalStatus::kInvalidShape,
                       EvalStatus::kError})
    if (s == to_string(e)) return e;
  fail("unknown evaluation status '{}' (known: ok, non_finite, diverged, invalid_shape, error)", s);
}

Objective::Objective(const DesignSpace& space, Evaluator& evaluator, std::vector<ConstraintBounds> constraints,
                     ObjectiveOptions options)
    : space_(space), evaluator_(evaluator), bounds_(std::move(constraints)), options_(options),
      start_(std::chrono::steady_clock::now()) {
  if (static_cast<int>(bounds_.size()) != evaluator_.num_constraints())
    fail("objective: {} constraint bounds for an evaluator with {} constraints", bounds_.size(),
         evaluator_.num_constraints());
  for (std::size_t j = 0; j < bounds_.size(); ++j) {
    const ConstraintBounds& b = bounds_[j];
    if (b.lower) {
      rows_.push_back({static_cast<int>(j), -1.0, *b.lower});
      row_labels_.push_back(fmt::format("{} >= {}", b.label, *b.lower));
    }
    if (b.upper) {
      rows_.push_back({static_cast<int>(j), 1.0, *b.upper});
      row_labels_.push_back(fmt::format("{} <= {}", b.label, *b.upper));
    }
  }
}

double Objective::elapsed_seconds() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
}

void Objective::replay(std::vector<EvaluationRecord> records) {
  replay_.assign(records.begin(), records.end());
}

void Objective::check_stop() const {
  if (!stop_reason_.empty()) throw StopRequested(stop_reason_);
  if (options_.interrupt && options_.interrupt->load()) throw StopRequested("interrupted");
  if (options_.max_evaluations > 0 && evaluations() >= options_.max_evaluations)
    throw StopRequested(fmt::format("max_evaluations ({}) reached", options_.max_evaluations));
  if (options_.max_seconds > 0 && elapsed_seconds() >= options_.max_seconds)
    throw StopRequested(fmt::format("max_seconds ({} s) reached", options_.max_seconds));
}

Objective::Point Objective::to_point(const EvaluationRecord& r) const {
  Point p;
  const bool failed = r.status != EvalStatus::kOk;
  p.ok = !failed || r.penalised;
  p.f = r.f;
  const int n = dim(), m = num_inequalities();
  if (r.gradient) p.grad = r.grad_x.size() ? r.grad_x : Eigen::VectorXd::Zero(n);
  p.c = Eigen::VectorXd::Zero(m);
  p.c_grad = Eigen::MatrixXd::Zero(m, n);
  const Eigen::VectorXd s = space_.scale();
  for (int i = 0; i < m; ++i) {
    const Row& row = rows_[static_cast<std::size_t>(i)];
    if (failed) {
      // A failed point: constraints reported as violated by 1 (no gradient information).
      p.c[i] = 1.0;
      continue;
    }
    p.c[i] = row.sign * (r.constraints[row.constraint] - row.bound);
    if (r.gradient) p.c_grad.row(i) = row.sign * r.constraint_grad.row(row.constraint).cwiseProduct(s.transpose());
  }
  return p;
}

const Objective::Point& Objective::evaluate(const Eigen::VectorXd& x, bool gradient) {
  if (x.size() != dim()) fail("objective: x has {} entries, the design space {}", x.size(), dim());
  // Cache hit at the same x, up to a few ulps (Ipopt recomputes its iterate and may hand back the
  // point it just evaluated with the last bit changed).
  const bool same_x = cached_ && ((x - cached_x_).array().abs() <=
                                  4 * std::numeric_limits<double>::epsilon() * x.array().abs().max(1e-300)).all();
  if (same_x && (cached_grad_ || !gradient)) return cached_point_;
  check_stop();

  EvaluationRecord r;
  r.index = evaluations();
  r.x = x;
  r.theta = space_.to_theta(x);
  r.gradient = gradient;
  if (!replay_.empty() && replay_.front().x == x && (replay_.front().gradient || !gradient)) {
    // Resume: the interrupted run asked for this very point here.
    EvaluationRecord old = replay_.front();
    replay_.pop_front();
    r = old;
    r.index = evaluations();
    r.replayed = true;
  } else {
    replay_.clear();  // diverged from the recorded run: simulate from here on
    const auto t0 = std::chrono::steady_clock::now();
    EvaluatorResult e = evaluator_.evaluate(r.theta, gradient);
    r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (e.status == EvalStatus::kOk && !std::isfinite(e.value)) {
      e.status = EvalStatus::kNonFinite;
      e.message = "the objective is not finite";
    }
    if (e.status == EvalStatus::kOk && gradient && !e.grad.allFinite()) {
      e.status = EvalStatus::kNonFinite;
      e.message = "the gradient is not finite";
    }
    if (e.status == EvalStatus::kOk && !e.constraints.allFinite()) {
      e.status = EvalStatus::kNonFinite;
      e.message = "a constraint is not finite";
    }
    r.status = e.status;
    r.message = e.message;
    const double sign = options_.sense == Sense::kMaximize ? -1.0 : 1.0;
    if (e.status == EvalStatus::kOk) {
      r.J = e.value;
      r.f = sign * e.value;
      if (gradient) {
        if (e.grad.size() != dim()) fail("evaluator: gradient of size {} for {} parameters", e.grad.size(), dim());
        r.grad_theta = e.grad;
        r.grad_x = space_.grad_to_x(sign * e.grad);
        r.constraint_grad = e.constraint_grad;
      }
      r.constraints = e.constraints;
    } else {
      r.J = std::numeric_limits<double>::quiet_NaN();
      if (options_.on_failure == FailurePolicy::kAbort) {
        r.f = std::numeric_limits<double>::quiet_NaN();
      } else {
        // Penalty value (used by the penalty policy, and by NLopt under backtrack).
        double worst = -std::numeric_limits<double>::infinity();
        for (const auto& h : history_)
          if (h.status == EvalStatus::kOk) worst = std::max(worst, h.f);
        r.f = std::isfinite(worst) ? worst + std::max(1.0, std::abs(worst)) : 1.0;
        r.penalised = options_.on_failure == FailurePolicy::kPenalty;
        if (gradient) r.grad_x = Eigen::VectorXd::Zero(dim());
      }
    }
  }
  r.elapsed = elapsed_seconds();
  history_.push_back(r);
  if (r.status != EvalStatus::kOk && options_.on_failure == FailurePolicy::kAbort) {
    cached_ = false;
    throw EvaluationAborted(fmt::format("evaluation {} failed ({}: {}); on_failure = abort", r.index,
                                        to_string(r.status), r.message));
  }
  cached_ = true;
  cached_grad_ = gradient;
  cached_x_ = x;
  cached_point_ = to_point(r);
  if (callback_ && !callback_(history_.back()) && stop_reason_.empty()) stop_reason_ = "stopped by the callback";
  return cached_point_;
}

std::optional<EvaluationRecord> Objective::best(double tol) const {
  std::optional<EvaluationRecord> out;
  for (const auto& r : history_) {
    if (r.status != EvalStatus::kOk) continue;
    if (space_.violation(r.theta) > tol) continue;
    bool ok = true;
    for (const Row& row : rows_) {
      const double c = row.sign * (r.constraints[row.constraint] - row.bound);
      if (c > tol * std::max(1.0, std::abs(row.bound))) ok = false;
    }
    if (!ok) continue;
    if (!out || r.f < out->f) out = r;
  }
  return out;
}

}  // namespace surfsup::design
