#include "ad/gradcheck.h"

#include <Eigen/Dense>
#include <gtest/gtest.h>

#include "core/error.h"
#include "tests/ad/expect_vjp.h"

namespace surfsup::ad {
namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;

// f(x) = A tanh(x): J = A diag(1 - tanh^2 x), J^T w = (1 - tanh^2 x) .* (A^T w).
struct TanhMap {
  MatrixXd a;
  explicit TanhMap(Index m, Index n) : a(MatrixXd::Random(m, n)) {}
  VectorXd f(const VectorXd& x) const { return a * x.array().tanh().matrix(); }
  VectorXd vjp(const VectorXd& x, const VectorXd& w) const {
    return (1 - x.array().tanh().square()) * (a.transpose() * w).array();
  }
};

TEST(Gradcheck, SmallProblemComparesTheFullJacobian) {
  const TanhMap map(6, 5);
  const VectorXd x = VectorXd::Random(5);
  const GradcheckReport r = test::expect_vjp_matches_fd(
      [&](const VectorXd& v) { return map.f(v); }, [&](const VectorXd& v, const VectorXd& w) { return map.vjp(v, w); },
      x);
  EXPECT_TRUE(r.full_jacobian);
  EXPECT_EQ(r.num_compared, 30);
}

TEST(Gradcheck, LargeProblemUsesRandomDirections) {
  const TanhMap map(150, 200);
  const VectorXd x = VectorXd::Random(200);
  const GradcheckReport r = test::expect_vjp_matches_fd(
      [&](const VectorXd& v) { return map.f(v); }, [&](const VectorXd& v, const VectorXd& w) { return map.vjp(v, w); },
      x);
  EXPECT_FALSE(r.full_jacobian);
  EXPECT_EQ(r.num_compared, GradcheckOptions{}.num_directions);
}

TEST(Gradcheck, FullJacobianCatchesAWrongEntry) {
  const TanhMap map(6, 5);
  const VectorXd x = VectorXd::Random(5);
  // The VJP drops the contribution of input 3 to output 2.
  const auto wrong_vjp = [&](const VectorXd& v, const VectorXd& w) {
    VectorXd g = map.vjp(v, w);
    g[3] -= w[2] * map.a(2, 3) * (1 - std::tanh(v[3]) * std::tanh(v[3]));
    return g;
  };
  const GradcheckReport r = check_vjp_against_fd([&](const VectorXd& v) { return map.f(v); }, wrong_vjp, x);
  EXPECT_GT(r.max_rel_error, 0.5);
  EXPECT_EQ(r.where, "J(2, 3)");
}

TEST(Gradcheck, RandomDirectionsCatchAWrongVjp) {
  const TanhMap map(150, 200);
  const VectorXd x = VectorXd::Random(200);
  const auto wrong_vjp = [&](const VectorXd& v, const VectorXd& w) { return VectorXd(1.01 * map.vjp(v, w)); };
  const GradcheckReport r = check_vjp_against_fd([&](const VectorXd& v) { return map.f(v); }, wrong_vjp, x);
  EXPECT_FALSE(r.full_jacobian);
  EXPECT_GT(r.max_rel_error, 1e-3);
}

TEST(Gradcheck, NamesTheWorstInput) {
  const TanhMap map(2, 3);
  const VectorXd x = VectorXd::Random(3);
  const auto wrong_vjp = [&](const VectorXd& v, const VectorXd& w) {
    VectorXd g = map.vjp(v, w);
    g[1] += 1.0;
    return g;
  };
  GradcheckOptions options;
  options.input_name = [](Index j) { return fmt::format("x{}", j); };
  const GradcheckReport r = check_vjp_against_fd([&](const VectorXd& v) { return map.f(v); }, wrong_vjp, x, options);
  EXPECT_NE(r.where.find("1 (x1)"), std::string::npos) << r.where;
}

TEST(Gradcheck, RejectsAVjpOfTheWrongSize) {
  const TanhMap map(2, 3);
  const VectorXd x = VectorXd::Random(3);
  EXPECT_THROW(check_vjp_against_fd([&](const VectorXd& v) { return map.f(v); },
                                    [](const VectorXd&, const VectorXd&) { return VectorXd(VectorXd::Zero(2)); }, x),
               Error);
}

}  // namespace
}  // namespace surfsup::ad
