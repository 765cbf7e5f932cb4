// Every backend on analytic toy objectives (no rollout) reaches the known optimum; callbacks'
// exceptions are kept; failure policies, limits and resume behave as design/objective.h says.
#include <cmath>
#include <stdexcept>

#include <gtest/gtest.h>

#include "design/objective.h"
#include "design/optimizers.h"
#include "tests/design/problem_text.h"

namespace surfsup::design {
namespace {

// J = -100 |theta - target|^2 (maximised); optional constraint g = |theta|^2; optional failure
// region (r1 > fail_above: non-finite) and an exception at call `throw_at`.
class Toy final : public Evaluator {
 public:
  Eigen::Vector2d target{0.2, 0.19};
  bool with_constraint = false;
  double fail_above = 1e9;
  int throw_at = -1;
  int calls = 0;

  int num_constraints() const override { return with_constraint ? 1 : 0; }
  EvaluatorResult evaluate(const Eigen::VectorXd& theta, bool gradient) override {
    if (calls++ == throw_at) throw std::runtime_error("boom in the toy evaluator");
    EvaluatorResult r;
    if (theta[0] > fail_above) {
      r.status = EvalStatus::kNonFinite;
      r.message = "toy divergence";
      return r;
    }
    const Eigen::Vector2d d = theta - target;
    r.value = -100.0 * d.squaredNorm();
    if (gradient) r.grad = -200.0 * d;
    if (with_constraint) {
      r.constraints = Eigen::VectorXd::Constant(1, theta.squaredNorm());
      if (gradient) r.constraint_grad = 2.0 * theta.transpose();
    } else {
      r.constraints.resize(0);
      r.constraint_grad.resize(0, 2);
    }
    return r;
  }
};

struct Fixture {
  Problem problem;
  std::unique_ptr<DesignSpace> space;
  std::unique_ptr<Optimizer> optimizer;
};

Fixture setup(const std::string& optimizer_toml, bool linear = true, int rollout_rows = 0) {
  std::string text = test::base_problem(optimizer_toml);
  if (!linear) text = test::edit(text, "linear = [\"r1 - r2 >= 0.02\"]\n", "");
  Fixture s;
  s.problem = load_problem_text(text, "toy.toml");
  s.space = std::make_unique<DesignSpace>(s.problem.design);
  s.optimizer = make_optimizer(s.problem.optimizer, static_cast<int>(s.problem.design.linear.size()), rollout_rows);
  return s;
}

std::vector<ConstraintBounds> circle(bool on) {
  if (!on) return {};
  return {ConstraintBounds{std::nullopt, 0.04, "|theta|^2"}};
}

struct Case {
  std::string toml;
  double tol;
};

const std::vector<Case>& constrained_backends() {
  static const std::vector<Case> c{
      {"backend = \"nlopt\"\nalgorithm = \"LD_MMA\"\n[optimizer.options]\nxtol_rel = 1e-7\n", 1e-4},
      {"backend = \"nlopt\"\nalgorithm = \"LD_CCSAQ\"\n[optimizer.options]\nxtol_rel = 1e-7\n", 1e-4},
      {"backend = \"nlopt\"\nalgorithm = \"LD_SLSQP\"\n[optimizer.options]\nxtol_rel = 1e-7\n", 1e-4},
      {"backend = \"nlopt\"\nalgorithm = \"LN_COBYLA\"\n[optimizer.options]\nxtol_rel = 1e-7\n", 1e-3},
      {"backend = \"ipopt\"\n", 1e-4},
      {"backend = \"ceres\"\n[optimizer.options]\nmax_iterations = 200\n", 1e-3}};
  return c;
}

Eigen::VectorXd run(Fixture& s, Toy& toy, bool with_constraint, ObjectiveOptions opts = {}) {
  Objective obj(*s.space, toy, circle(with_constraint), opts);
  const OptimizeResult r = s.optimizer->minimize(obj, s.space->to_x(s.problem.start()));
  EXPECT_NE(r.status, OptimizeStatus::kFailed) << s.optimizer->name() << ": " << r.message;
  // Ceres meets constraints through a penalty, to O(|grad f| / penalty): 4e-5 here.
  const auto best = obj.best(1e-4);
  EXPECT_TRUE(best.has_value()) << s.optimizer->name();
  return best ? best->theta : Eigen::VectorXd::Constant(2, NAN);
}

TEST(Optimizers, LinearConstraintActiveOptimum) {
  // Closest point to (0.2, 0.19) with r1 - r2 >= 0.02: (0.205, 0.185).
  for (const Case& c : constrained_backends()) {
    Fixture s = setup(c.toml);
    SCOPED_TRACE(s.optimizer->name());
    Toy toy;
    const Eigen::VectorXd t = run(s, toy, false);
    EXPECT_NEAR(t[0], 0.205, c.tol);
    EXPECT_NEAR(t[1], 0.185, c.tol);
  }
}

TEST(Optimizers, LinearAndRolloutConstraintsBothActive) {
  // r1 - r2 = 0.02 and r1^2 + r2^2 = 0.04 (both multipliers positive).
  const double r1 = (0.04 + std::sqrt(0.0016 + 8 * 0.0396)) / 4, r2 = r1 - 0.02;
  for (const Case& c : constrained_backends()) {
    Fixture s = setup(c.toml, true, 1);
    SCOPED_TRACE(s.optimizer->name());
    Toy toy;
    toy.with_constraint = true;
    const Eigen::VectorXd t = run(s, toy, true);
    EXPECT_NEAR(t[0], r1, c.tol);
    EXPECT_NEAR(t[1], r2, c.tol);
  }
}

TEST(Optimizers, BoundsOnlyAlgorithmsReachABound) {
  // Target (0.3, 0.1) lies beyond r1's upper bound 0.28: optimum (0.28, 0.1).
  for (const std::string alg : {"LD_LBFGS", "LN_BOBYQA", "LD_MMA"}) {
    Fixture s = setup("backend = \"nlopt\"\nalgorithm = \"" + alg + "\"\n[optimizer.options]\nxtol_rel = 1e-8\n", false);
    SCOPED_TRACE(alg);
    Toy toy;
    toy.target = {0.3, 0.1};
    const Eigen::VectorXd t = run(s, toy, false);
    EXPECT_NEAR(t[0], 0.28, 1e-4);
    EXPECT_NEAR(t[1], 0.1, 1e-4);
  }
  for (const std::string b : {"ipopt", "ceres"}) {
    Fixture s = setup("backend = \"" + b + "\"\n", false);
    SCOPED_TRACE(b);
    Toy toy;
    toy.target = {0.3, 0.1};
    const Eigen::VectorXd t = run(s, toy, false);
    EXPECT_NEAR(t[0], 0.28, 1e-4);
    EXPECT_NEAR(t[1], 0.1, 1e-4);
  }
}

TEST(Optimizers, ExceptionsInCallbacksAreKeptAndReported) {
  for (const Case& c : constrained_backends()) {
    Fixture s = setup(c.toml);
    SCOPED_TRACE(s.optimizer->name());
    Toy toy;
    toy.throw_at = 3;
    Objective obj(*s.space, toy, {}, {});
    const OptimizeResult r = s.optimizer->minimize(obj, s.space->to_x(s.problem.start()));
    EXPECT_EQ(r.status, OptimizeStatus::kFailed);
    EXPECT_NE(r.message.find("boom in the toy evaluator"), std::string::npos) << r.message;
    EXPECT_EQ(toy.calls, 4);  // nothing evaluated after the exception
  }
}

TEST(Optimizers, MaxEvaluationsStopsCleanly) {
  for (const Case& c : constrained_backends()) {
    Fixture s = setup(c.toml);
    SCOPED_TRACE(s.optimizer->name());
    Toy toy;
    ObjectiveOptions o;
    o.max_evaluations = 4;
    Objective obj(*s.space, toy, {}, o);
    const OptimizeResult r = s.optimizer->minimize(obj, s.space->to_x(s.problem.start()));
    EXPECT_EQ(r.status, OptimizeStatus::kStopped) << r.message;
    EXPECT_NE(r.message.find("max_evaluations"), std::string::npos) << r.message;
    EXPECT_EQ(obj.evaluations(), 4);
    EXPECT_EQ(toy.calls, 4);
  }
}

TEST(Optimizers, CallbackCanStop) {
  Fixture s = setup(constrained_backends()[0].toml);
  Toy toy;
  Objective obj(*s.space, toy, {}, {});
  obj.set_callback([](const EvaluationRecord& r) { return r.index < 2; });
  const OptimizeResult r = s.optimizer->minimize(obj, s.space->to_x(s.problem.start()));
  EXPECT_EQ(r.status, OptimizeStatus::kStopped);
  EXPECT_EQ(obj.evaluations(), 3);
}

TEST(Objective, FailurePolicies) {
  // The optimum (0.205, 0.185) lies in the failing region r1 > 0.2: the best feasible point is
  // then at most r1 = 0.2 and every failure is recorded.
  for (const std::string b : {"ipopt", "ceres"}) {
    Fixture s = setup("backend = \"" + b + "\"\n");
    SCOPED_TRACE(b + " backtrack");
    Toy toy;
    toy.fail_above = 0.2;
    ObjectiveOptions o;
    o.max_evaluations = 300;  // Ipopt keeps cutting steps at the wall of failures
    Objective obj(*s.space, toy, {}, o);
    s.optimizer->minimize(obj, s.space->to_x(s.problem.start()));
    const auto best = obj.best(1e-5);
    ASSERT_TRUE(best.has_value());
    EXPECT_LE(best->theta[0], 0.2);
    EXPECT_GT(best->J, -100.0 * (0.12 - 0.2) * (0.12 - 0.2) - 100.0 * (0.05 - 0.19) * (0.05 - 0.19));
  }
  {
    Fixture s = setup(constrained_backends()[0].toml);
    Toy toy;
    toy.fail_above = 0.15;
    ObjectiveOptions o;
    o.on_failure = FailurePolicy::kPenalty;
    Objective obj(*s.space, toy, {}, o);
    s.optimizer->minimize(obj, s.space->to_x(s.problem.start()));
    int failed = 0;
    for (const auto& h : obj.history())
      if (h.status != EvalStatus::kOk) {
        ++failed;
        EXPECT_TRUE(h.penalised);
        EXPECT_TRUE(std::isnan(h.J));
        EXPECT_GT(h.f, obj.history()[0].f);
      }
    EXPECT_GT(failed, 0);
    EXPECT_LE(obj.best()->theta[0], 0.15);
  }
  {
    Fixture s = setup(constrained_backends()[0].toml);
    Toy toy;
    toy.fail_above = 0.15;
    ObjectiveOptions o;
    o.on_failure = FailurePolicy::kAbort;
    Objective obj(*s.space, toy, {}, o);
    const OptimizeResult r = s.optimizer->minimize(obj, s.space->to_x(s.problem.start()));
    EXPECT_EQ(r.status, OptimizeStatus::kAborted);
    EXPECT_NE(r.message.find("toy divergence"), std::string::npos) << r.message;
    EXPECT_EQ(obj.history().back().status, EvalStatus::kNonFinite);
  }
}

TEST(Objective, CacheServesValueAndGradientSeparately) {
  Fixture s = setup(constrained_backends()[0].toml);
  Toy toy;
  Objective obj(*s.space, toy, {}, {});
  const Eigen::VectorXd x = s.space->to_x(s.problem.start());
  obj.evaluate(x, false);
  obj.evaluate(x, false);
  EXPECT_EQ(toy.calls, 1);
  const Objective::Point& p = obj.evaluate(x, true);  // needs the gradient: evaluates again
  EXPECT_EQ(toy.calls, 2);
  obj.evaluate(x, false);
  obj.evaluate(x, true);
  EXPECT_EQ(toy.calls, 2);
  // df/dx = scale * (-dJ/dtheta) = scale * 200 (theta - target).
  EXPECT_NEAR(p.grad[0], 0.1 * 200.0 * (0.12 - 0.2), 1e-12);
  EXPECT_NEAR(p.grad[1], 1.0 * 200.0 * (0.05 - 0.19), 1e-12);
}

TEST(Objective, ReplayRetracesAnInterruptedRun) {
  for (const Case& c : constrained_backends()) {
    Fixture s = setup(c.toml);
    SCOPED_TRACE(s.optimizer->name());
    Toy full_toy;
    Objective full(*s.space, full_toy, {}, {});
    s.optimizer->minimize(full, s.space->to_x(s.problem.start()));

    Toy cut_toy;
    ObjectiveOptions o;
    o.max_evaluations = 5;
    Objective cut(*s.space, cut_toy, {}, o);
    s.optimizer->minimize(cut, s.space->to_x(s.problem.start()));
    ASSERT_EQ(cut.evaluations(), 5);

    Toy resumed_toy;
    Objective resumed(*s.space, resumed_toy, {}, {});
    resumed.replay(cut.history());
    s.optimizer->minimize(resumed, s.space->to_x(s.problem.start()));
    ASSERT_EQ(resumed.evaluations(), full.evaluations());
    for (int i = 0; i < resumed.evaluations(); ++i) {
      EXPECT_EQ(resumed.history()[static_cast<std::size_t>(i)].replayed, i < 5);
      EXPECT_EQ(resumed.history()[static_cast<std::size_t>(i)].x, full.history()[static_cast<std::size_t>(i)].x);
    }
    EXPECT_EQ(resumed_toy.calls, full_toy.calls - 5);
  }
}

}  // namespace
}  // namespace surfsup::design
