#include "design/difference_gradient.h"

#include <utility>

#include "core/error.h"

namespace surfsup::design {

DifferenceGradient::DifferenceGradient(Evaluator& inner, Eigen::VectorXd lower, Eigen::VectorXd upper, double step)
    : inner_(inner), lower_(std::move(lower)), upper_(std::move(upper)), step_(step) {
  if (lower_.size() != upper_.size()) fail("difference gradient: {} lower and {} upper bounds", lower_.size(), upper_.size());
  if (!(step_ > 0.0 && step_ <= 0.5)) fail("difference gradient: step {} is outside (0, 0.5]", step_);
  for (Eigen::Index i = 0; i < lower_.size(); ++i)
    if (!(upper_[i] > lower_[i])) fail("difference gradient: parameter {} has an empty range [{}, {}]", i, lower_[i], upper_[i]);
}

std::unique_ptr<DifferenceGradient> differences_for(const OptimizerSpec& optimizer, Evaluator& inner,
                                                    const DesignSpace& space) {
  if (optimizer.gradient != OptimizerSpec::Gradient::kDifferences) return nullptr;
  return std::make_unique<DifferenceGradient>(inner, space.theta_lower(), space.theta_upper(), optimizer.difference_step);
}

EvaluatorResult DifferenceGradient::evaluate(const Eigen::VectorXd& theta, bool gradient) {
  if (theta.size() != lower_.size()) fail("difference gradient: theta has {} entries, the bounds {}", theta.size(), lower_.size());
  EvaluatorResult r = inner_.evaluate(theta, false);
  if (!gradient || r.status != EvalStatus::kOk) return r;
  const Eigen::Index dim = theta.size();
  const Eigen::Index nc = r.constraints.size();
  r.grad.setZero(dim);
  r.constraint_grad.setZero(nc, dim);
  for (Eigen::Index i = 0; i < dim; ++i) {
    const double h = step_ * (upper_[i] - lower_[i]);
    // Each side: its point, value and constraints; theta itself where the side is out of bounds
    // or failed.
    struct Side {
      double t;
      double J;
      Eigen::VectorXd g;
    };
    EvaluatorResult failed;
    bool any_failed = false;
    auto side = [&](double t) -> Side {
      if (t < lower_[i] || t > upper_[i]) return {theta[i], r.value, r.constraints};
      Eigen::VectorXd p = theta;
      p[i] = t;
      EvaluatorResult s = inner_.evaluate(p, false);
      if (s.status != EvalStatus::kOk) {
        if (!any_failed) failed = std::move(s);
        any_failed = true;
        return {theta[i], r.value, r.constraints};
      }
      return {t, s.value, std::move(s.constraints)};
    };
    const Side a = side(theta[i] + h), b = side(theta[i] - h);
    if (a.t == b.t) {  // both sides out of bounds or failed: no difference for this parameter
      EvaluatorResult out = std::move(failed);
      if (!any_failed) {
        out.status = EvalStatus::kError;
        out.message = "no difference step fits the bounds";
      }
      out.message = "difference gradient for parameter " + std::to_string(i) + ": " + out.message;
      return out;
    }
    r.grad[i] = (a.J - b.J) / (a.t - b.t);
    if (nc > 0) r.constraint_grad.col(i) = (a.g - b.g) / (a.t - b.t);
  }
  return r;
}

}  // namespace surfsup::design
