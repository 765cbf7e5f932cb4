// Sdf::vjp — the adjoint of (F, grad F) at N points with respect to the points and the shape
// parameters — checked with the project's generic finite-difference helper.
#include <gtest/gtest.h>

#include "../ad/expect_vjp.h"
#include "sdf/csg.h"
#include "sdf/primitives.h"
#include "sdf/transform.h"
#include "sdf_checks.h"

namespace surfsup::sdf {
namespace {

// f(p, theta) = [F(p_i); grad F(p_i)] for the points and parameters in `at`; with
// `values_only`, f = [F(p_i)] and the VJP gets dL_dgrad = 0 (its first-order fast path).
void expect_sdf_vjp_matches_fd(const SdfPtr& s, const Points& p0, bool values_only = false) {
  const int n = static_cast<int>(p0.rows()), np = s->num_params();
  ad::ParamBuffer<double> at;
  at.add("p", n, 3);
  at.add("theta", 1, np);
  for (int i = 0; i < n; ++i)
    for (int k = 0; k < 3; ++k) at.view("p")(i, k) = p0(i, k);
  at.view("theta") = s->param_values().transpose();
  const Eigen::VectorXd theta0 = s->param_values();
  auto unpack = [&](const ad::ParamBuffer<double>& b) {
    Points p(n, 3);
    for (int i = 0; i < n; ++i)
      for (int k = 0; k < 3; ++k) p(i, k) = b.view("p")(i, k);
    s->set_params(b.view("theta").row(0).transpose());
    return p;
  };
  const ad::test::BufferFunction f = [&](const ad::ParamBuffer<double>& b) {
    Points p = unpack(b);
    Eigen::VectorXd F;
    Points G;
    s->values_and_gradients(p, F, G);
    if (values_only) return F;
    Eigen::VectorXd out(4 * n);
    out.head(n) = F;
    for (int i = 0; i < n; ++i) out.segment(n + 3 * i, 3) = G.row(i).transpose();
    return out;
  };
  const ad::test::BufferVjp vjp = [&](const ad::ParamBuffer<double>& b, const Eigen::VectorXd& w,
                                      ad::ParamBuffer<double>& grad) {
    Points p = unpack(b);
    Points dL_dgrad = Points::Zero(n, 3), dL_dp = Points::Zero(n, 3);
    if (!values_only)
      for (int i = 0; i < n; ++i) dL_dgrad.row(i) = w.segment(n + 3 * i, 3).transpose();
    Eigen::VectorXd dL_dtheta = Eigen::VectorXd::Zero(np);
    s->vjp(p, w.head(n), dL_dgrad, &dL_dp, &dL_dtheta);
    for (int i = 0; i < n; ++i)
      for (int k = 0; k < 3; ++k) grad.view("p")(i, k) += dL_dp(i, k);
    grad.view("theta").row(0) += dL_dtheta.transpose();
  };
  ad::test::expect_vjp_matches_fd(at, f, vjp);
  s->set_params(theta0);
}

TEST(SdfVjp, FunnelWithTransformMatchesFiniteDifferences) {
  auto s = std::make_shared<Transform>(std::make_shared<Funnel>(0.3, 0.4, 0.25, 0.05), Eigen::Vector3d(0.1, 0.0, 0.2),
                                       Eigen::Vector3d(1, 0, 0), 0.3, 1.2);
  expect_sdf_vjp_matches_fd(s, testing::random_points(6, Eigen::Vector3d(-0.3, -0.3, -0.1), Eigen::Vector3d(0.5, 0.3, 0.5), 71));
}

TEST(SdfVjp, SmoothUnionMatchesFiniteDifferences) {
  auto s = std::make_shared<Csg>(CsgOp::kUnion,
                                 std::vector<SdfPtr>{std::make_shared<Torus>(0.3, 0.1), std::make_shared<Sphere>(0.2)},
                                 0.05);
  expect_sdf_vjp_matches_fd(s, testing::random_points(6, Eigen::Vector3d::Constant(-0.4), Eigen::Vector3d::Constant(0.4), 72));
}

TEST(SdfVjp, BowlMatchesFiniteDifferences) {
  expect_sdf_vjp_matches_fd(std::make_shared<Bowl>(0.3, 0.1, 0.02),
                            testing::random_points(6, Eigen::Vector3d::Constant(-0.4), Eigen::Vector3d::Constant(0.4), 73));
}

// dL_dgrad = 0 takes the first-order path (no Hessian products): still the adjoint of F.
TEST(SdfVjp, WithoutAGradientPartMatchesFiniteDifferencesOfF) {
  auto funnel = std::make_shared<Transform>(std::make_shared<Funnel>(0.3, 0.4, 0.25, 0.05), Eigen::Vector3d(0.1, 0.0, 0.2),
                                            Eigen::Vector3d(1, 0, 0), 0.3, 1.2);
  expect_sdf_vjp_matches_fd(funnel, testing::random_points(6, Eigen::Vector3d(-0.3, -0.3, -0.1), Eigen::Vector3d(0.5, 0.3, 0.5), 74),
                            true);
  expect_sdf_vjp_matches_fd(std::make_shared<Bowl>(0.3, 0.1, 0.02),
                            testing::random_points(6, Eigen::Vector3d::Constant(-0.4), Eigen::Vector3d::Constant(0.4), 75), true);
}

}  // namespace
}  // namespace surfsup::sdf
