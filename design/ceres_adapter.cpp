#include "design/ceres_adapter.h"

#include <cmath>

#include <ceres/ceres.h>
#include <fmt/format.h>

#include "core/error.h"

namespace surfsup::design {
namespace {

class BoxedFunction final : public ceres::FirstOrderFunction {
 public:
  BoxedFunction(Objective& objective, double penalty)
      : objective_(objective), lo_(objective.space().x_lower()), hi_(objective.space().x_upper()),
        A_(objective.space().linear_A_x()), b_(objective.space().linear_b()), penalty_(penalty) {}

  int NumParameters() const override { return objective_.dim(); }

  Eigen::VectorXd to_x(const Eigen::VectorXd& z) const {
    return lo_ + (hi_ - lo_).cwiseProduct(((1.0 + z.array().sin()) * 0.5).matrix());
  }
  Eigen::VectorXd to_z(const Eigen::VectorXd& x) const {
    Eigen::VectorXd z(x.size());
    for (Eigen::Index i = 0; i < x.size(); ++i) {
      const double w = hi_[i] - lo_[i];
      if (w <= 0) {
        z[i] = 0;
        continue;
      }
      const double u = std::clamp((x[i] - lo_[i]) / w, 1e-3, 1.0 - 1e-3);
      z[i] = std::asin(2.0 * u - 1.0);
    }
    return z;
  }

  bool Evaluate(const double* parameters, double* cost, double* gradient) const override {
    if (error_) return false;
    try {
      const Eigen::VectorXd z = Eigen::Map<const Eigen::VectorXd>(parameters, NumParameters());
      const Eigen::VectorXd x = to_x(z);
      const bool want = gradient != nullptr;
      const Objective::Point& p = objective_.evaluate(x, want);
      if (!p.ok) return false;
      double f = p.f;
      Eigen::VectorXd g = want ? p.grad : Eigen::VectorXd();
      // Penalty of the violated constraints.
      const Eigen::VectorXd lin = b_ - A_ * x;
      for (Eigen::Index j = 0; j < lin.size(); ++j)
        if (lin[j] > 0) {
          f += 0.5 * penalty_ * lin[j] * lin[j];
          if (want) g -= penalty_ * lin[j] * A_.row(j).transpose();
        }
      for (Eigen::Index j = 0; j < p.c.size(); ++j)
        if (p.c[j] > 0) {
          f += 0.5 * penalty_ * p.c[j] * p.c[j];
          if (want) g += penalty_ * p.c[j] * p.c_grad.row(j).transpose();
        }
      *cost = f;
      if (want) {
        const Eigen::ArrayXd dx_dz = (hi_ - lo_).array() * 0.5 * z.array().cos();
        Eigen::Map<Eigen::VectorXd>(gradient, NumParameters()) = (g.array() * dx_dz).matrix();
      }
      return true;
    } catch (...) {
      error_ = std::current_exception();
      return false;
    }
  }

  mutable std::exception_ptr error_;

 private:
  Objective& objective_;
  Eigen::VectorXd lo_, hi_;
  Eigen::MatrixXd A_;
  Eigen::VectorXd b_;
  double penalty_;
};

class AbortOnError final : public ceres::IterationCallback {
 public:
  explicit AbortOnError(const BoxedFunction& f) : f_(f) {}
  ceres::CallbackReturnType operator()(const ceres::IterationSummary&) override {
    return f_.error_ ? ceres::SOLVER_ABORT : ceres::SOLVER_CONTINUE;
  }

 private:
  const BoxedFunction& f_;
};

double number_of(const OptionValue& o) {
  if (auto d = std::get_if<double>(&o.value)) return *d;
  if (auto i = std::get_if<std::int64_t>(&o.value)) return static_cast<double>(*i);
  fail("{}: {}: expected a number, got {}", o.where, o.path, o.to_string());
}
int integer_of(const OptionValue& o, int lo) {
  auto i = std::get_if<std::int64_t>(&o.value);
  if (!i) fail("{}: {}: expected an integer, got {}", o.where, o.path, o.to_string());
  if (*i < lo || *i > 1000000) fail("{}: {}: must be in [{}, 1000000], got {}", o.where, o.path, lo, *i);
  return static_cast<int>(*i);
}
double positive(const OptionValue& o) {
  const double v = number_of(o);
  if (!(v > 0) || !std::isfinite(v)) fail("{}: {}: must be positive and finite, got {}", o.where, o.path, o.to_string());
  return v;
}

}  // namespace

CeresOptimizer::CeresOptimizer(const OptimizerSpec& spec) {
  for (const OptionValue& o : spec.options) {
    if (o.key == "max_iterations") max_iterations_ = integer_of(o, 1);
    else if (o.key == "function_tolerance") function_tolerance_ = positive(o);
    else if (o.key == "gradient_tolerance") gradient_tolerance_ = positive(o);
    else if (o.key == "parameter_tolerance") parameter_tolerance_ = positive(o);
    else if (o.key == "max_lbfgs_rank") max_lbfgs_rank_ = integer_of(o, 1);
    else if (o.key == "penalty") penalty_ = positive(o);
    else if (o.key == "progress") {
      auto b = std::get_if<bool>(&o.value);
      if (!b) fail("{}: {}: expected true or false, got {}", o.where, o.path, o.to_string());
      progress_ = *b;
    } else if (o.key == "line_search_type") {
      auto s = std::get_if<std::string>(&o.value);
      if (!s || (*s != "wolfe" && *s != "armijo"))
        fail("{}: {}: expected \"wolfe\" or \"armijo\", got {}", o.where, o.path, o.to_string());
      line_search_ = *s;
    } else {
      fail("{}: {}: Ceres has no option '{}' (known: max_iterations, function_tolerance, gradient_tolerance, "
           "parameter_tolerance, max_lbfgs_rank, line_search_type, penalty, progress)",
           o.where, o.path, o.key);
    }
  }
}

OptimizeResult CeresOptimizer::minimize(Objective& objective, const Eigen::VectorXd& x0) {
  auto* fn = new BoxedFunction(objective, penalty_);  // owned by the problem
  ceres::GradientProblem problem(fn);
  Eigen::VectorXd z = fn->to_z(x0);
  ceres::GradientProblemSolver::Options opts;
  opts.line_search_direction_type = ceres::LBFGS;
  opts.line_search_type = line_search_ == "armijo" ? ceres::ARMIJO : ceres::WOLFE;
  opts.max_num_iterations = max_iterations_;
  opts.function_tolerance = function_tolerance_;
  opts.gradient_tolerance = gradient_tolerance_;
  opts.parameter_tolerance = parameter_tolerance_;
  opts.max_lbfgs_rank = max_lbfgs_rank_;
  opts.minimizer_progress_to_stdout = progress_;
  opts.logging_type = progress_ ? ceres::PER_MINIMIZER_ITERATION : ceres::SILENT;
  AbortOnError abort_cb(*fn);
  opts.callbacks.push_back(&abort_cb);
  ceres::GradientProblemSolver::Summary summary;
  ceres::Solve(opts, problem, z.data(), &summary);
  OptimizeResult out;
  out.x_final = fn->to_x(z);
  out.iterations = static_cast<int>(summary.iterations.size());
  if (fn->error_) return result_from_exception(fn->error_, out.x_final);
  out.message = fmt::format("{}: {}", ceres::TerminationTypeToString(summary.termination_type), summary.message);
  out.status = summary.termination_type == ceres::CONVERGENCE     ? OptimizeStatus::kConverged
               : summary.termination_type == ceres::NO_CONVERGENCE ? OptimizeStatus::kStopped
                                                                   : OptimizeStatus::kFailed;
  return out;
}

}  // namespace surfsup::design
