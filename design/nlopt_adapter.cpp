#include "design/nlopt_adapter.h"

#include <algorithm>
#include <cmath>
#include <exception>
#include <map>

#include <fmt/format.h>
#include <nlopt.h>

#include "core/error.h"

namespace surfsup::design {
namespace {

struct AlgorithmInfo {
  nlopt_algorithm id;
  bool gradient;
  bool constraints;
  bool ccsa;  // MMA / CCSAQ inner parameters
};

const std::map<std::string, AlgorithmInfo>& table() {
  static const std::map<std::string, AlgorithmInfo> t{
      {"LD_MMA", {NLOPT_LD_MMA, true, true, true}},       {"LD_CCSAQ", {NLOPT_LD_CCSAQ, true, true, true}},
      {"LD_SLSQP", {NLOPT_LD_SLSQP, true, true, false}},  {"LD_LBFGS", {NLOPT_LD_LBFGS, true, false, false}},
      {"LN_COBYLA", {NLOPT_LN_COBYLA, false, true, false}}, {"LN_BOBYQA", {NLOPT_LN_BOBYQA, false, false, false}}};
  return t;
}

double number_of(const OptionValue& o) {
  if (auto d = std::get_if<double>(&o.value)) return *d;
  if (auto i = std::get_if<std::int64_t>(&o.value)) return static_cast<double>(*i);
  fail("{}: {}: expected a number, got {}", o.where, o.path, o.to_string());
}

struct Callback {
  Objective* objective = nullptr;
  nlopt_opt opt = nullptr;
  bool gradient = true;
  Eigen::MatrixXd A;
  Eigen::VectorXd b;
  std::exception_ptr error;
};

double objective_cb(unsigned n, const double* x, double* grad, void* data) {
  auto* cb = static_cast<Callback*>(data);
  try {
    const Eigen::VectorXd xv = Eigen::Map<const Eigen::VectorXd>(x, n);
    const Objective::Point& p = cb->objective->evaluate(xv, grad != nullptr);
    if (grad) Eigen::Map<Eigen::VectorXd>(grad, n) = p.grad;
    return p.f;  // failed points carry the penalty value under backtrack and penalty alike
  } catch (...) {
    if (!cb->error) cb->error = std::current_exception();
    nlopt_force_stop(cb->opt);
    if (grad) std::fill(grad, grad + n, 0.0);
    return 0.0;
  }
}

void constraint_cb(unsigned m, double* result, unsigned n, const double* x, double* grad, void* data) {
  auto* cb = static_cast<Callback*>(data);
  try {
    const Eigen::VectorXd xv = Eigen::Map<const Eigen::VectorXd>(x, n);
    const auto nl = cb->A.rows();
    Eigen::Map<Eigen::VectorXd> r(result, m);
    r.head(nl) = cb->b - cb->A * xv;
    Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> g(grad, grad ? m : 0, n);
    if (grad) g.topRows(nl) = -cb->A;
    if (m > nl) {
      const Objective::Point& p = cb->objective->evaluate(xv, grad != nullptr);
      r.tail(m - nl) = p.c;
      if (grad) g.bottomRows(m - nl) = p.c_grad;
    }
  } catch (...) {
    if (!cb->error) cb->error = std::current_exception();
    nlopt_force_stop(cb->opt);
    std::fill(result, result + m, 0.0);
    if (grad) std::fill(grad, grad + static_cast<std::size_t>(m) * n, 0.0);
  }
}

}  // namespace

struct NloptOptimizer::Impl {
  std::string algorithm;
  AlgorithmInfo info{};
  std::vector<OptionValue> options;
  double xtol_rel = 1e-4;
  double constraint_tol = 1e-8;
};

std::vector<std::string> NloptOptimizer::algorithms() {
  std::vector<std::string> out;
  for (const auto& [k, v] : table()) out.push_back(k);
  return out;
}

NloptOptimizer::NloptOptimizer(const OptimizerSpec& spec, int num_linear, int num_rollout_rows)
    : impl_(std::make_unique<Impl>()) {
  const auto it = table().find(spec.algorithm);
  if (it == table().end()) {
    std::string list;
    for (const auto& a : algorithms()) list += (list.empty() ? "" : ", ") + a;
    fail("{}: optimizer.algorithm: unknown NLopt algorithm '{}' (allowed: {})", spec.algorithm_where, spec.algorithm,
         list);
  }
  impl_->algorithm = spec.algorithm;
  impl_->info = it->second;
  if (!impl_->info.constraints && num_linear + num_rollout_rows > 0)
    fail("{}: optimizer.algorithm: {} supports bounds only, but the problem has {} linear and {} rollout "
         "constraint(s) (use LD_MMA, LD_CCSAQ, LD_SLSQP or LN_COBYLA)",
         spec.algorithm_where, spec.algorithm, num_linear, num_rollout_rows);
  std::vector<std::string> known{"ftol_rel", "ftol_abs", "xtol_rel", "xtol_abs", "stopval", "constraint_tol"};
  if (!impl_->info.gradient) known.push_back("initial_step");
  if (spec.algorithm == "LD_LBFGS" || spec.algorithm == "LD_SLSQP") known.push_back("vector_storage");
  if (impl_->info.ccsa)
    for (const char* k : {"inner_maxeval", "dual_ftol_rel", "dual_xtol_rel", "dual_maxeval", "verbosity"}) known.push_back(k);
  for (const OptionValue& o : spec.options) {
    if (std::find(known.begin(), known.end(), o.key) == known.end()) {
      std::string list;
      for (const auto& k : known) list += (list.empty() ? "" : ", ") + k;
      fail("{}: {}: NLopt {} has no option '{}' (known: {})", o.where, o.path, spec.algorithm, o.key, list);
    }
    const double v = number_of(o);
    const bool integer = o.key == "vector_storage" || o.key == "inner_maxeval" || o.key == "dual_maxeval" ||
                         o.key == "verbosity";
    if (integer && !std::holds_alternative<std::int64_t>(o.value))
      fail("{}: {}: expected an integer, got {}", o.where, o.path, o.to_string());
    if (o.key != "stopval" && !(v >= 0 && std::isfinite(v)))
      fail("{}: {}: must be >= 0 and finite, got {}", o.where, o.path, o.to_string());
    if (o.key == "initial_step" && !(v > 0)) fail("{}: {}: must be positive, got {}", o.where, o.path, o.to_string());
    if (o.key == "xtol_rel") impl_->xtol_rel = v;
    if (o.key == "constraint_tol") impl_->constraint_tol = v;
  }
  impl_->options = spec.options;
}

NloptOptimizer::~NloptOptimizer() = default;

std::string NloptOptimizer::name() const { return "nlopt " + impl_->algorithm; }

OptimizeResult NloptOptimizer::minimize(Objective& objective, const Eigen::VectorXd& x0) {
  const unsigned n = static_cast<unsigned>(objective.dim());
  nlopt_opt opt = nlopt_create(impl_->info.id, n);
  if (!opt) fail("nlopt: cannot create {} in {} dimensions", impl_->algorithm, n);
  struct Destroy {
    nlopt_opt o;
    ~Destroy() { nlopt_destroy(o); }
  } destroy{opt};

  Callback cb;
  cb.objective = &objective;
  cb.opt = opt;
  cb.A = objective.space().linear_A_x();
  cb.b = objective.space().linear_b();
  const Eigen::VectorXd lo = objective.space().x_lower(), hi = objective.space().x_upper();
  nlopt_set_lower_bounds(opt, lo.data());
  nlopt_set_upper_bounds(opt, hi.data());
  nlopt_set_min_objective(opt, objective_cb, &cb);
  const unsigned m = static_cast<unsigned>(cb.A.rows() + objective.num_inequalities());
  if (m > 0) {
    const std::vector<double> tol(m, impl_->constraint_tol);
    if (nlopt_add_inequality_mconstraint(opt, m, constraint_cb, &cb, tol.data()) != NLOPT_SUCCESS)
      fail("nlopt {}: cannot add {} inequality constraints: {}", impl_->algorithm, m, nlopt_get_errmsg(opt));
  }
  nlopt_set_xtol_rel(opt, impl_->xtol_rel);
  for (const OptionValue& o : impl_->options) {
    const double v = number_of(o);
    if (o.key == "ftol_rel") nlopt_set_ftol_rel(opt, v);
    else if (o.key == "ftol_abs") nlopt_set_ftol_abs(opt, v);
    else if (o.key == "xtol_abs") nlopt_set_xtol_abs1(opt, v);
    else if (o.key == "stopval") nlopt_set_stopval(opt, v);
    else if (o.key == "initial_step") nlopt_set_initial_step1(opt, v);
    else if (o.key == "vector_storage") nlopt_set_vector_storage(opt, static_cast<unsigned>(v));
    else if (o.key == "xtol_rel" || o.key == "constraint_tol") continue;
    else if (nlopt_set_param(opt, o.key.c_str(), v) != NLOPT_SUCCESS)
      fail("{}: {}: NLopt rejected the value {}", o.where, o.path, o.to_string());
  }

  std::vector<double> x(x0.data(), x0.data() + x0.size());
  double f = 0;
  const nlopt_result r = nlopt_optimize(opt, x.data(), &f);
  OptimizeResult out;
  out.x_final = Eigen::Map<const Eigen::VectorXd>(x.data(), n);
  if (cb.error) return result_from_exception(cb.error, out.x_final);
  out.message = nlopt_result_to_string(r);
  if (r > 0) {
    out.status = OptimizeStatus::kConverged;
  } else if (r == NLOPT_FORCED_STOP) {
    out.status = OptimizeStatus::kStopped;
  } else {
    out.status = OptimizeStatus::kFailed;
    const char* msg = nlopt_get_errmsg(opt);
    if (msg) out.message += std::string(": ") + msg;
  }
  return out;
}

}  // namespace surfsup::design
