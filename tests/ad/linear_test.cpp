#include "ad/linear.h"

#include <omp.h>

#include <gtest/gtest.h>

#include "core/error.h"
#include "tests/ad/expect_vjp.h"

namespace surfsup::ad {
namespace {

using test::as_mat;
using test::flat;

constexpr Index kN = 5, kIn = 4, kOut = 3;

struct LinearCase {
  ParamBuffer<double> at;
  Index x, w, b;
  LinearCase() : x(at.add("x", kN, kIn)), w(at.add("w", kIn, kOut)), b(at.add("b", 1, kOut)) {
    std::mt19937_64 rng(11);
    test::fill_random(at, rng);
  }
  Eigen::VectorXd f(const ParamBuffer<double>& p) const {
    Mat<double> y(kN, kOut);
    linear_forward<double>(p.view(x), p.view(w), p.view(b), y);
    return flat(y);
  }
  void vjp(const ParamBuffer<double>& p, const Eigen::VectorXd& dy, ParamBuffer<double>& g) const {
    linear_vjp<double>(p.view(x), p.view(w), as_mat(dy, kN, kOut), g.view(x), g.view(w), g.view(b));
  }
};

TEST(Linear, ForwardIsXTimesWPlusB) {
  const LinearCase c;
  const auto x = c.at.view(c.x);
  const auto w = c.at.view(c.w);
  const auto b = c.at.view(c.b);
  const Eigen::VectorXd y = c.f(c.at);
  for (Index i = 0; i < kN; ++i) {
    for (Index j = 0; j < kOut; ++j) {
      EXPECT_NEAR(y[i * kOut + j], x.row(i).dot(w.col(j)) + b(0, j), 1e-14);
    }
  }
}

TEST(Linear, GradientsOfInputAndParametersMatchFiniteDifferences) {
  const LinearCase c;
  test::expect_vjp_matches_fd(
      c.at, [&](const ParamBuffer<double>& p) { return c.f(p); },
      [&](const ParamBuffer<double>& p, const Eigen::VectorXd& dy, ParamBuffer<double>& g) { c.vjp(p, dy, g); });
}

TEST(Linear, WithoutBiasGradientsMatchFiniteDifferences) {
  const LinearCase c;
  const Mat<double> no_bias;
  test::expect_vjp_matches_fd(
      c.at,
      [&](const ParamBuffer<double>& p) {
        Mat<double> y(kN, kOut);
        linear_forward<double>(p.view(c.x), p.view(c.w), no_bias, y);
        return flat(y);
      },
      [&](const ParamBuffer<double>& p, const Eigen::VectorXd& dy, ParamBuffer<double>& g) {
        linear_vjp<double>(p.view(c.x), p.view(c.w), as_mat(dy, kN, kOut), g.view(c.x), g.view(c.w), nullptr);
      });
}

TEST(Linear, VjpAddsIntoGradients) {
  const LinearCase c;
  test::expect_vjp_adds(c.at, kN * kOut,
                        [&](const ParamBuffer<double>& p, const Eigen::VectorXd& dy, ParamBuffer<double>& g) {
                          c.vjp(p, dy, g);
                        });
}

TEST(Linear, NullGradientsAreSkipped) {
  const LinearCase c;
  std::mt19937_64 rng(3);
  const Mat<double> dy = test::random_mat<double>(kN, kOut, rng);
  ParamBuffer<double> all = c.at.zeros_like();
  linear_vjp<double>(c.at.view(c.x), c.at.view(c.w), dy, all.view(c.x), all.view(c.w), all.view(c.b));
  ParamBuffer<double> only_w = c.at.zeros_like();
  linear_vjp<double>(c.at.view(c.x), c.at.view(c.w), dy, nullptr, only_w.view(c.w), nullptr);
  EXPECT_EQ(only_w.view(c.w), all.view(c.w));
  EXPECT_EQ(only_w.view(c.x).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ(only_w.view(c.b).cwiseAbs().maxCoeff(), 0.0);
}

TEST(Linear, FloatAndDoubleForwardAgree) {
  const LinearCase c;
  const ParamBuffer<float> pf = c.at.cast<float>();
  Mat<float> yf(kN, kOut);
  linear_forward<float>(pf.view(c.x), pf.view(c.w), pf.view(c.b), yf);
  const Eigen::VectorXd yd = c.f(c.at);
  EXPECT_LT(test::max_rel_diff(flat(yf.cast<double>()), yd), 1e-5);
}

TEST(Linear, BiasGradientOverManyRowsIsBitwiseIndependentOfThreadCount) {
  // Many reduction chunks, large enough for the parallel path.
  constexpr Index kRows = 3000, kWide = 64;
  std::mt19937_64 rng(4);
  const Mat<float> x = test::random_mat<float>(kRows, 2, rng);
  const Mat<float> w = test::random_mat<float>(2, kWide, rng);
  const Mat<float> dy = test::random_mat<float>(kRows, kWide, rng);
  const int threads = omp_get_max_threads();
  Mat<float> db1 = Mat<float>::Zero(1, kWide), db4 = Mat<float>::Zero(1, kWide);
  omp_set_num_threads(1);
  linear_vjp<float>(x, w, dy, nullptr, nullptr, db1);
  omp_set_num_threads(4);
  linear_vjp<float>(x, w, dy, nullptr, nullptr, db4);
  omp_set_num_threads(threads);
  EXPECT_EQ(db1, db4);
  const Mat<double> expected = dy.cast<double>().colwise().sum();
  EXPECT_LT(test::max_rel_diff(db1.cast<double>(), expected), 1e-5);
}

TEST(Linear, RejectsMismatchedShapes) {
  const Mat<double> x = Mat<double>::Zero(2, 3), w = Mat<double>::Zero(4, 5), b = Mat<double>::Zero(1, 5);
  Mat<double> y(2, 5);
  EXPECT_THROW(linear_forward<double>(x, w, b, y), Error);
  const Mat<double> w_ok = Mat<double>::Zero(3, 5), b_bad = Mat<double>::Zero(1, 4);
  EXPECT_THROW(linear_forward<double>(x, w_ok, b_bad, y), Error);
  Mat<double> y_bad(3, 5);
  EXPECT_THROW(linear_forward<double>(x, w_ok, b, y_bad), Error);
}

}  // namespace
}  // namespace surfsup::ad
