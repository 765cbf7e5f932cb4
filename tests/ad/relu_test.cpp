#include "ad/relu.h"

#include <gtest/gtest.h>

#include "tests/ad/expect_vjp.h"

namespace surfsup::ad {
namespace {

using test::as_mat;
using test::flat;

constexpr Index kRows = 6, kCols = 5;

struct ReluCase {
  ParamBuffer<double> at;
  Index x;
  ReluCase() : x(at.add("x", kRows, kCols)) {
    std::mt19937_64 rng(5);
    at.view(x) = test::random_away_from_zero(kRows, kCols, 0.1, rng);  // no kinks within the FD step
  }
  Eigen::VectorXd f(const ParamBuffer<double>& p) const {
    Mat<double> y(kRows, kCols);
    relu_forward<double>(p.view(x), y);
    return flat(y);
  }
  void vjp(const ParamBuffer<double>& p, const Eigen::VectorXd& dy, ParamBuffer<double>& g) const {
    Mat<double> y(kRows, kCols);
    relu_forward<double>(p.view(x), y);
    relu_vjp<double>(y, as_mat(dy, kRows, kCols), g.view(x));
  }
};

TEST(Relu, ForwardClampsNegativesToZero) {
  const ReluCase c;
  const Eigen::VectorXd y = c.f(c.at);
  const auto x = c.at.view(c.x);
  for (Index k = 0; k < x.size(); ++k) EXPECT_EQ(y[k], x.data()[k] > 0 ? x.data()[k] : 0.0);
}

TEST(Relu, InPlaceForwardMatches) {
  const ReluCase c;
  Mat<double> y = c.at.view(c.x);
  relu_forward<double>(y, y);
  EXPECT_EQ(flat(y), c.f(c.at));
}

TEST(Relu, GradientMatchesFiniteDifferences) {
  const ReluCase c;
  test::expect_vjp_matches_fd(
      c.at, [&](const ParamBuffer<double>& p) { return c.f(p); },
      [&](const ParamBuffer<double>& p, const Eigen::VectorXd& dy, ParamBuffer<double>& g) { c.vjp(p, dy, g); });
}

TEST(Relu, VjpAddsIntoGradients) {
  const ReluCase c;
  test::expect_vjp_adds(c.at, kRows * kCols,
                        [&](const ParamBuffer<double>& p, const Eigen::VectorXd& dy, ParamBuffer<double>& g) {
                          c.vjp(p, dy, g);
                        });
}

TEST(Relu, InPlaceVjpEqualsAddingVjpIntoZeros) {
  const ReluCase c;
  std::mt19937_64 rng(8);
  const Mat<double> dy = test::random_mat<double>(kRows, kCols, rng);
  Mat<double> y(kRows, kCols);
  relu_forward<double>(c.at.view(c.x), y);
  Mat<double> added = Mat<double>::Zero(kRows, kCols);
  relu_vjp<double>(y, dy, added);
  Mat<double> in_place = dy;
  relu_vjp_in_place<double>(y, in_place);
  EXPECT_EQ(in_place, added);
}

}  // namespace
}  // namespace surfsup::ad
