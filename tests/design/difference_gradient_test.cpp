// DifferenceGradient (design/difference_gradient.h): central differences at a design-scale step,
// one-sided at bounds and failures, the slope over fine-scale jumps, and its costs.
#include "design/difference_gradient.h"

#include <cmath>
#include <vector>

#include <gtest/gtest.h>

#include "core/error.h"

namespace surfsup::design {
namespace {

// J = a . theta + theta^T B theta / 2 + jump * sign(sin(theta_0 / period)) (a fine-scale
// discontinuity); one constraint g = theta_0 * theta_1. Fails where theta_0 > fail_above.
class Analytic final : public Evaluator {
 public:
  Eigen::Vector2d a{0.3, -1.2};
  Eigen::Matrix2d B = (Eigen::Matrix2d() << 2.0, 0.5, 0.5, -1.0).finished();
  double jump = 0.0, period = 1.0;
  double fail_above = 1e9;
  std::vector<Eigen::VectorXd> asked;
  int gradients_asked = 0;

  int num_constraints() const override { return 1; }
  EvaluatorResult evaluate(const Eigen::VectorXd& theta, bool gradient) override {
    asked.push_back(theta);
    gradients_asked += gradient;
    EvaluatorResult r;
    if (theta[0] > fail_above) {
      r.status = EvalStatus::kDiverged;
      r.message = "diverged beyond " + std::to_string(fail_above);
      return r;
    }
    r.value = a.dot(theta) + 0.5 * theta.dot(B * theta);
    if (jump != 0.0) r.value += jump * (std::sin(theta[0] / period) >= 0 ? 1.0 : -1.0);
    r.constraints = Eigen::VectorXd::Constant(1, theta[0] * theta[1]);
    return r;
  }
  Eigen::Vector2d exact_grad(const Eigen::Vector2d& t) const { return a + B * t; }
};

const Eigen::Vector2d kLower{0.0, -1.0}, kUpper{1.0, 1.0};

TEST(DifferenceGradient, IsExactOnAQuadraticAndGivesTheConstraintsToo) {
  Analytic f;
  DifferenceGradient d(f, kLower, kUpper, 0.05);
  const Eigen::Vector2d t{0.4, 0.2};
  const EvaluatorResult r = d.evaluate(t, true);
  ASSERT_EQ(r.status, EvalStatus::kOk);
  // Central differences are exact for a quadratic (up to rounding), whatever the step.
  EXPECT_NEAR(r.grad[0], f.exact_grad(t)[0], 1e-12);
  EXPECT_NEAR(r.grad[1], f.exact_grad(t)[1], 1e-12);
  EXPECT_NEAR(r.value, f.a.dot(t) + 0.5 * t.dot(f.B * t), 1e-15);
  ASSERT_EQ(r.constraint_grad.rows(), 1);
  EXPECT_NEAR(r.constraint_grad(0, 0), t[1], 1e-12);
  EXPECT_NEAR(r.constraint_grad(0, 1), t[0], 1e-12);
  // One value plus two per parameter, none with the inner evaluator's own gradient; the steps
  // are 0.05 of each range (0.05 and 0.1).
  ASSERT_EQ(f.asked.size(), 5u);
  EXPECT_EQ(f.gradients_asked, 0);
  EXPECT_DOUBLE_EQ(f.asked[1][0], 0.45);
  EXPECT_DOUBLE_EQ(f.asked[2][0], 0.35);
  EXPECT_DOUBLE_EQ(f.asked[3][1], 0.2 + 0.1);
  EXPECT_DOUBLE_EQ(f.asked[4][1], 0.2 - 0.1);
}

TEST(DifferenceGradient, AValueAloneCostsOneEvaluation) {
  Analytic f;
  DifferenceGradient d(f, kLower, kUpper, 0.05);
  const EvaluatorResult r = d.evaluate(Eigen::Vector2d{0.4, 0.2}, false);
  EXPECT_EQ(r.status, EvalStatus::kOk);
  EXPECT_EQ(f.asked.size(), 1u);
  EXPECT_EQ(r.grad.size(), 0);
}

TEST(DifferenceGradient, StaysInsideTheBoundsWithOneSidedDifferences) {
  Analytic f;
  f.B.setZero();  // linear: a one-sided difference is exact too
  DifferenceGradient d(f, kLower, kUpper, 0.1);
  const Eigen::Vector2d t{0.97, -0.95};  // within one step of r0's upper and r1's lower bound
  const EvaluatorResult r = d.evaluate(t, true);
  ASSERT_EQ(r.status, EvalStatus::kOk);
  EXPECT_NEAR(r.grad[0], f.a[0], 1e-12);
  EXPECT_NEAR(r.grad[1], f.a[1], 1e-12);
  for (const Eigen::VectorXd& p : f.asked) {
    EXPECT_GE(p[0], kLower[0]);
    EXPECT_LE(p[0], kUpper[0]);
    EXPECT_GE(p[1], kLower[1]);
    EXPECT_LE(p[1], kUpper[1]);
  }
  EXPECT_EQ(f.asked.size(), 3u);  // theta, then one side per parameter
}

TEST(DifferenceGradient, AFailedSideFallsBackToTheOtherAndBothFailedIsAFailure) {
  Analytic f;
  f.B.setZero();
  f.fail_above = 0.55;
  DifferenceGradient d(f, kLower, kUpper, 0.1);
  const EvaluatorResult one = d.evaluate(Eigen::Vector2d{0.5, 0.0}, true);  // 0.6 fails, 0.4 does not
  ASSERT_EQ(one.status, EvalStatus::kOk);
  EXPECT_NEAR(one.grad[0], f.a[0], 1e-12);
  // theta_0 at its lower bound (the minus side is out of bounds) and the plus side failing.
  Analytic h;
  h.fail_above = 0.45;
  DifferenceGradient k(h, Eigen::Vector2d{0.45, -1.0}, Eigen::Vector2d{0.55, 1.0}, 0.5);
  const EvaluatorResult failed = k.evaluate(Eigen::Vector2d{0.45, 0.0}, true);
  EXPECT_EQ(failed.status, EvalStatus::kDiverged);
  EXPECT_NE(failed.message.find("parameter 0"), std::string::npos) << failed.message;
  EXPECT_NE(failed.message.find("diverged beyond"), std::string::npos) << failed.message;
}

TEST(DifferenceGradient, SeesTheDesignScaleSlopeThroughFineScaleJumps) {
  // J jumps by +-0.01 every 1e-4 in theta_0 (as the funnel's 200-step objective does at 0.1 % of
  // its range, results/design/landscapes.md) on top of a slope of 0.3 + 2 theta_0 + 0.5 theta_1.
  Analytic f;
  f.jump = 0.01;
  f.period = 1e-4 / 3.14159265358979;
  const Eigen::Vector2d t{0.4, 0.2};
  const double slope = f.exact_grad(t)[0];  // 1.2
  DifferenceGradient d(f, kLower, kUpper, 0.02);
  const EvaluatorResult r = d.evaluate(t, true);
  ASSERT_EQ(r.status, EvalStatus::kOk);
  // The jump changes a difference over 2h = 0.04 by at most 2 jump / 2h = 0.5.
  EXPECT_NEAR(r.grad[0], slope, 2 * f.jump / (2 * 0.02));
  EXPECT_GT(r.grad[0], 0.5 * slope);
  // A step at the jumps' own scale measures the jumps, not the slope.
  DifferenceGradient fine(f, kLower, kUpper, 1e-6);
  double worst = 0;
  for (int i = 0; i < 20; ++i) {
    const EvaluatorResult q = fine.evaluate(Eigen::Vector2d{0.4 + 1.7e-5 * i, 0.2}, true);
    worst = std::max(worst, std::abs(q.grad[0] - slope));
  }
  EXPECT_GT(worst, 100 * slope);
}

TEST(DifferenceGradient, RefusesInconsistentArguments) {
  Analytic f;
  EXPECT_THROW(DifferenceGradient(f, kLower, kUpper, 0.0), Error);
  EXPECT_THROW(DifferenceGradient(f, kLower, kUpper, 0.6), Error);
  EXPECT_THROW(DifferenceGradient(f, Eigen::Vector2d{0.0, 1.0}, kUpper, 0.1), Error);
  EXPECT_THROW(DifferenceGradient(f, Eigen::VectorXd::Zero(3), kUpper, 0.1), Error);
  DifferenceGradient d(f, kLower, kUpper, 0.1);
  EXPECT_THROW(d.evaluate(Eigen::VectorXd::Zero(3), true), Error);
}

}  // namespace
}  // namespace surfsup::design
