#include "ad/layer_norm.h"

#include <cmath>

#include <omp.h>

#include <gtest/gtest.h>

#include "tests/ad/expect_vjp.h"

namespace surfsup::ad {
namespace {

using test::as_mat;
using test::flat;

constexpr Index kRows = 4, kCols = 7;

struct LayerNormCase {
  ParamBuffer<double> at;
  Index x, gain, bias;
  LayerNormCase() : x(at.add("x", kRows, kCols)), gain(at.add("gain", 1, kCols)), bias(at.add("bias", 1, kCols)) {
    std::mt19937_64 rng(21);
    test::fill_random(at, rng);
    at.view(x) *= 3.0;  // rows of various scales and offsets
    at.view(x).row(1).array() += 2.0;
  }
  Eigen::VectorXd f(const ParamBuffer<double>& p) const {
    Mat<double> y(kRows, kCols);
    LayerNormSaved<double> saved;
    layer_norm_forward<double>(p.view(x), p.view(gain), p.view(bias), y, saved);
    return flat(y);
  }
  void vjp(const ParamBuffer<double>& p, const Eigen::VectorXd& dy, ParamBuffer<double>& g) const {
    Mat<double> y(kRows, kCols);
    LayerNormSaved<double> saved;
    layer_norm_forward<double>(p.view(x), p.view(gain), p.view(bias), y, saved);
    layer_norm_vjp<double>(p.view(x), p.view(gain), saved, as_mat(dy, kRows, kCols), g.view(x), g.view(gain),
                           g.view(bias));
  }
};

TEST(LayerNorm, UnitGainZeroBiasGivesZeroMeanUnitVarianceRows) {
  LayerNormCase c;
  c.at.fill(c.gain, 1.0);
  c.at.fill(c.bias, 0.0);
  Mat<double> y(kRows, kCols);
  LayerNormSaved<double> saved;
  layer_norm_forward<double>(c.at.view(c.x), c.at.view(c.gain), c.at.view(c.bias), y, saved);
  for (Index i = 0; i < kRows; ++i) {
    const auto xi = c.at.view(c.x).row(i).array();
    const double var = (xi - xi.mean()).square().mean();
    EXPECT_NEAR(saved.mean[i], xi.mean(), 1e-14);
    EXPECT_NEAR(saved.rstd[i], 1.0 / std::sqrt(var + kLayerNormEps), 1e-12);
    EXPECT_NEAR(y.row(i).mean(), 0.0, 1e-14);
    EXPECT_NEAR(y.row(i).array().square().mean(), var / (var + kLayerNormEps), 1e-12);
  }
}

TEST(LayerNorm, GradientsOfInputGainAndBiasMatchFiniteDifferences) {
  const LayerNormCase c;
  test::expect_vjp_matches_fd(
      c.at, [&](const ParamBuffer<double>& p) { return c.f(p); },
      [&](const ParamBuffer<double>& p, const Eigen::VectorXd& dy, ParamBuffer<double>& g) { c.vjp(p, dy, g); });
}

TEST(LayerNorm, VjpAddsIntoGradients) {
  const LayerNormCase c;
  test::expect_vjp_adds(c.at, kRows * kCols,
                        [&](const ParamBuffer<double>& p, const Eigen::VectorXd& dy, ParamBuffer<double>& g) {
                          c.vjp(p, dy, g);
                        });
}

TEST(LayerNorm, FloatAndDoubleForwardAgree) {
  const LayerNormCase c;
  const ParamBuffer<float> pf = c.at.cast<float>();
  Mat<float> yf(kRows, kCols);
  LayerNormSaved<float> saved;
  layer_norm_forward<float>(pf.view(c.x), pf.view(c.gain), pf.view(c.bias), yf, saved);
  EXPECT_LT(test::max_rel_diff(flat(yf.cast<double>()), c.f(c.at)), 1e-5);
}

TEST(LayerNorm, GainAndBiasGradientsOverManyRowsAreBitwiseIndependentOfThreadCount) {
  constexpr Index kMany = 3000, kWide = 64;
  std::mt19937_64 rng(5);
  const Mat<float> x = test::random_mat<float>(kMany, kWide, rng);
  const Mat<float> gain = test::random_mat<float>(1, kWide, rng);
  const Mat<float> bias = test::random_mat<float>(1, kWide, rng);
  const Mat<float> dy = test::random_mat<float>(kMany, kWide, rng);
  Mat<float> y(kMany, kWide);
  LayerNormSaved<float> saved;
  layer_norm_forward<float>(x, gain, bias, y, saved);
  const int threads = omp_get_max_threads();
  Mat<float> dg1 = Mat<float>::Zero(1, kWide), db1 = dg1, dg4 = dg1, db4 = dg1;
  omp_set_num_threads(1);
  layer_norm_vjp<float>(x, gain, saved, dy, nullptr, dg1, db1);
  omp_set_num_threads(4);
  layer_norm_vjp<float>(x, gain, saved, dy, nullptr, dg4, db4);
  omp_set_num_threads(threads);
  EXPECT_EQ(dg1, dg4);
  EXPECT_EQ(db1, db4);
  // Against a double reference: dL_dgain = sum_i dy_i * xhat_i, dL_dbias = sum_i dy_i.
  const Mat<double> xd = x.cast<double>();
  Mat<double> xhat(kMany, kWide);
  for (Index i = 0; i < kMany; ++i) {
    const double mean = xd.row(i).mean();
    const double var = (xd.row(i).array() - mean).square().mean();
    xhat.row(i) = (xd.row(i).array() - mean) / std::sqrt(var + kLayerNormEps);
  }
  const Mat<double> dg_ref = (dy.cast<double>().array() * xhat.array()).colwise().sum();
  const Mat<double> db_ref = dy.cast<double>().colwise().sum();
  EXPECT_LT(test::max_rel_diff(dg1.cast<double>(), dg_ref), 1e-4);
  EXPECT_LT(test::max_rel_diff(db1.cast<double>(), db_ref), 1e-4);
}

}  // namespace
}  // namespace surfsup::ad
