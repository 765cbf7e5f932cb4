#include "design/ipopt_adapter.h"

#include <cmath>
#include <sstream>

#include <IpIpoptApplication.hpp>
#include <IpTNLP.hpp>
#include <fmt/format.h>

#include "core/error.h"

namespace surfsup::design {
namespace {

using Ipopt::Index;
using Ipopt::Number;

constexpr double kInf = 2e19;  // beyond Ipopt's default nlp_*_bound_inf (1e19)

class DesignTnlp final : public Ipopt::TNLP {
 public:
  DesignTnlp(Objective& objective, const Eigen::VectorXd& x0)
      : objective_(objective), x0_(x0), A_(objective.space().linear_A_x()), b_(objective.space().linear_b()) {}

  bool get_nlp_info(Index& n, Index& m, Index& nnz_jac_g, Index& nnz_h_lag, IndexStyleEnum& index_style) override {
    n = objective_.dim();
    m = static_cast<Index>(A_.rows()) + objective_.num_inequalities();
    nnz_jac_g = n * m;
    nnz_h_lag = 0;
    index_style = C_STYLE;
    return true;
  }
  bool get_bounds_info(Index n, Number* x_l, Number* x_u, Index m, Number* g_l, Number* g_u) override {
    const Eigen::VectorXd lo = objective_.space().x_lower(), hi = objective_.space().x_upper();
    for (Index i = 0; i < n; ++i) {
      x_l[i] = lo[i];
      x_u[i] = hi[i];
    }
    const Index nl = static_cast<Index>(A_.rows());
    for (Index j = 0; j < m; ++j) {
      g_l[j] = j < nl ? b_[j] : -kInf;
      g_u[j] = j < nl ? kInf : 0.0;
    }
    return true;
  }
  bool get_starting_point(Index n, bool init_x, Number* x, bool init_z, Number*, Number*, Index, bool init_lambda,
                          Number*) override {
    if (!init_x || init_z || init_lambda) return false;
    for (Index i = 0; i < n; ++i) x[i] = x0_[i];
    return true;
  }
  bool eval_f(Index n, const Number* x, bool, Number& obj_value) override {
    return guard([&] {
      const Objective::Point& p = objective_.evaluate(Eigen::Map<const Eigen::VectorXd>(x, n), true);
      obj_value = p.f;
      return p.ok;
    });
  }
  bool eval_grad_f(Index n, const Number* x, bool, Number* grad_f) override {
    return guard([&] {
      const Objective::Point& p = objective_.evaluate(Eigen::Map<const Eigen::VectorXd>(x, n), true);
      Eigen::Map<Eigen::VectorXd>(grad_f, n) = p.grad;
      return p.ok;
    });
  }
  bool eval_g(Index n, const Number* x, bool, Index m, Number* g) override {
    return guard([&] {
      const Eigen::Map<const Eigen::VectorXd> xv(x, n);
      const Index nl = static_cast<Index>(A_.rows());
      Eigen::Map<Eigen::VectorXd> gv(g, m);
      gv.head(nl) = A_ * xv;
      if (m == nl) return true;
      const Objective::Point& p = objective_.evaluate(xv, true);
      gv.tail(m - nl) = p.c;
      return p.ok;
    });
  }
  bool eval_jac_g(Index n, const Number* x, bool, Index m, Index, Index* iRow, Index* jCol, Number* values) override {
    if (!values) {
      for (Index j = 0, k = 0; j < m; ++j)
        for (Index i = 0; i < n; ++i, ++k) {
          iRow[k] = j;
          jCol[k] = i;
        }
      return true;
    }
    return guard([&] {
      const Eigen::Map<const Eigen::VectorXd> xv(x, n);
      const Index nl = static_cast<Index>(A_.rows());
      Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> J(values, m, n);
      J.topRows(nl) = A_;
      if (m == nl) return true;
      const Objective::Point& p = objective_.evaluate(xv, true);
      J.bottomRows(m - nl) = p.c_grad;
      return p.ok;
    });
  }
  bool intermediate_callback(Ipopt::AlgorithmMode, Index iter, Number, Number, Number, Number, Number, Number, Number,
                             Number, Index, const Ipopt::IpoptData*, Ipopt::IpoptCalculatedQuantities*) override {
    iterations_ = iter;
    return !error_;
  }
  void finalize_solution(Ipopt::SolverReturn status, Index n, const Number* x, const Number*, const Number*, Index,
                         const Number*, const Number*, Number, const Ipopt::IpoptData*,
                         Ipopt::IpoptCalculatedQuantities*) override {
    status_ = status;
    x_final_ = Eigen::Map<const Eigen::VectorXd>(x, n);
  }

  std::exception_ptr error_;
  Ipopt::SolverReturn status_ = Ipopt::INTERNAL_ERROR;
  Eigen::VectorXd x_final_;
  int iterations_ = 0;

 private:
  template <class F>
  bool guard(F&& f) {
    if (error_) return false;
    try {
      return f();
    } catch (...) {
      error_ = std::current_exception();
      return false;
    }
  }
  Objective& objective_;
  Eigen::VectorXd x0_;
  Eigen::MatrixXd A_;
  Eigen::VectorXd b_;
};

const char* solver_return_name(Ipopt::SolverReturn s) {
  switch (s) {
    case Ipopt::SUCCESS: return "SUCCESS";
    case Ipopt::MAXITER_EXCEEDED: return "MAXITER_EXCEEDED";
    case Ipopt::CPUTIME_EXCEEDED: return "CPUTIME_EXCEEDED";
    case Ipopt::STOP_AT_TINY_STEP: return "STOP_AT_TINY_STEP";
    case Ipopt::STOP_AT_ACCEPTABLE_POINT: return "STOP_AT_ACCEPTABLE_POINT";
    case Ipopt::LOCAL_INFEASIBILITY: return "LOCAL_INFEASIBILITY";
    case Ipopt::USER_REQUESTED_STOP: return "USER_REQUESTED_STOP";
    case Ipopt::FEASIBLE_POINT_FOUND: return "FEASIBLE_POINT_FOUND";
    case Ipopt::DIVERGING_ITERATES: return "DIVERGING_ITERATES";
    case Ipopt::RESTORATION_FAILURE: return "RESTORATION_FAILURE";
    case Ipopt::ERROR_IN_STEP_COMPUTATION: return "ERROR_IN_STEP_COMPUTATION";
    case Ipopt::INVALID_NUMBER_DETECTED: return "INVALID_NUMBER_DETECTED";
    case Ipopt::TOO_FEW_DEGREES_OF_FREEDOM: return "TOO_FEW_DEGREES_OF_FREEDOM";
    case Ipopt::INVALID_OPTION: return "INVALID_OPTION";
    case Ipopt::OUT_OF_MEMORY: return "OUT_OF_MEMORY";
    default: return "INTERNAL_ERROR";
  }
}

Ipopt::SmartPtr<Ipopt::IpoptApplication> make_app() {
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app = IpoptApplicationFactory();
  app->Options()->SetIntegerValue("print_level", 0);
  app->Options()->SetStringValue("sb", "yes");
  std::istringstream no_file;  // never read ./ipopt.opt
  if (app->Initialize(no_file) != Ipopt::Solve_Succeeded) fail("ipopt: initialisation failed");
  app->Options()->SetStringValue("hessian_approximation", "limited-memory");
  app->Options()->SetNumericValue("tol", 1e-6);
  return app;
}

// Checks o against Ipopt's registry, then sets it. Throws Error naming the key.
void set_option(Ipopt::IpoptApplication& app, const OptionValue& o) {
  Ipopt::SmartPtr<const Ipopt::RegisteredOption> reg = app.RegOptions()->GetOption(o.key);
  if (!Ipopt::IsValid(reg)) fail("{}: {}: Ipopt has no option '{}'", o.where, o.path, o.key);
  const auto bad = [&](const char* expected) {
    fail("{}: {}: Ipopt option '{}' expects {}, got {} ({})", o.where, o.path, o.key, expected, o.to_string(),
         reg->ShortDescription());
  };
  bool ok = false;
  switch (reg->Type()) {
    case Ipopt::OT_Number: {
      double v;
      if (auto d = std::get_if<double>(&o.value)) v = *d;
      else if (auto i = std::get_if<std::int64_t>(&o.value)) v = static_cast<double>(*i);
      else bad("a number");
      if (!reg->IsValidNumberSetting(v)) bad("a number in its valid range");
      ok = app.Options()->SetNumericValue(o.key, v, false);
      break;
    }
    case Ipopt::OT_Integer: {
      auto i = std::get_if<std::int64_t>(&o.value);
      if (!i) bad("an integer");
      if (!reg->IsValidIntegerSetting(static_cast<Index>(*i))) bad("an integer in its valid range");
      ok = app.Options()->SetIntegerValue(o.key, static_cast<Index>(*i), false);
      break;
    }
    case Ipopt::OT_String: {
      auto s = std::get_if<std::string>(&o.value);
      if (!s) bad("a string");
      if (!reg->IsValidStringSetting(*s)) bad("one of its listed values");
      ok = app.Options()->SetStringValue(o.key, *s, false);
      break;
    }
    default: bad("a value of a known type");
  }
  if (!ok) fail("{}: {}: Ipopt rejected {}", o.where, o.path, o.to_string());
}

}  // namespace

IpoptOptimizer::IpoptOptimizer(const OptimizerSpec& spec) : options_(spec.options) {
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app = make_app();
  for (const OptionValue& o : options_) set_option(*app, o);
}

IpoptOptimizer::~IpoptOptimizer() = default;

OptimizeResult IpoptOptimizer::minimize(Objective& objective, const Eigen::VectorXd& x0) {
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app = make_app();
  for (const OptionValue& o : options_) set_option(*app, o);
  Ipopt::SmartPtr<DesignTnlp> nlp = new DesignTnlp(objective, x0);
  const Ipopt::ApplicationReturnStatus status = app->OptimizeTNLP(Ipopt::SmartPtr<Ipopt::TNLP>(Ipopt::GetRawPtr(nlp)));
  OptimizeResult out;
  out.x_final = nlp->x_final_.size() ? nlp->x_final_ : x0;
  out.iterations = nlp->iterations_;
  if (nlp->error_) return result_from_exception(nlp->error_, out.x_final);
  out.message = solver_return_name(nlp->status_);
  if (status == Ipopt::Solve_Succeeded || status == Ipopt::Solved_To_Acceptable_Level ||
      status == Ipopt::Search_Direction_Becomes_Too_Small)
    out.status = OptimizeStatus::kConverged;
  else if (status == Ipopt::User_Requested_Stop || status == Ipopt::Maximum_Iterations_Exceeded ||
           status == Ipopt::Maximum_CpuTime_Exceeded)
    out.status = OptimizeStatus::kStopped;
  else
    out.status = OptimizeStatus::kFailed;
  out.message += fmt::format(" (application status {})", static_cast<int>(status));
  return out;
}

}  // namespace surfsup::design
