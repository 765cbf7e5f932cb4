// model/sdf_features.h: the SDF features' stencil gradient and its VJP.
#include "model/sdf_features.h"

#include <cmath>
#include <limits>
#include <random>

#include <gtest/gtest.h>

#include "../ad/expect_vjp.h"
#include "core/error.h"
#include "sdf/primitives.h"
#include "sdf/transform.h"

namespace surfsup::model {
namespace {

using sdf::Points;

Points random_points(Eigen::Index n, const Eigen::RowVector3d& lo, const Eigen::RowVector3d& hi, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Points p(n, 3);
  for (Eigen::Index i = 0; i < n; ++i)
    for (int d = 0; d < 3; ++d) p(i, d) = lo[d] + (hi[d] - lo[d]) * u(rng);
  return p;
}

// The funnel of problems/funnel.toml's start (R 0.3, H 0.2, r1 0.16, r2 0.05), not translated.
sdf::SdfPtr funnel() { return std::make_shared<sdf::Funnel>(0.3, 0.2, 0.16, 0.05); }

TEST(SdfFeatureSampler, WithoutAStencilIsTheExactGradientBitwise) {
  const sdf::SdfPtr s = funnel();
  const Points x = random_points(200, {-0.4, -0.4, -0.3}, {0.4, 0.4, 0.3}, 1);
  Eigen::VectorXd F, F0;
  Points g, g0;
  SdfFeatureSampler(0.0).sample(*s, x, F, g);
  s->values_and_gradients(x, F0, g0);
  EXPECT_EQ(F, F0);
  EXPECT_EQ(g, g0);
}

TEST(SdfFeatureSampler, IsExactAtAPlaneAndSecondOrderAwayFromTheMedialSet) {
  const Points x = random_points(100, {-1, -1, -1}, {1, 1, 1}, 2);
  Eigen::VectorXd F, F0;
  Points g, g0;
  const sdf::Plane plane(Eigen::Vector3d(1, 2, 3), 0.1);
  SdfFeatureSampler(0.01).sample(plane, x, F, g);
  plane.values_and_gradients(x, F0, g0);
  EXPECT_LT((F - F0).cwiseAbs().maxCoeff(), 1e-15);  // F by the double evaluation, F0 by the Jet3 one
  EXPECT_LT((g - g0).cwiseAbs().maxCoeff(), 1e-12);
  // A sphere of radius 0.2 seen from 0.1-0.5 m off its surface: F = |x| - a, whose third
  // derivatives are O(1 / |x|^2), so the error is O(h^2 / |x|^2) and falls 4x when h halves.
  const sdf::Sphere sphere(0.2);
  Points y = random_points(100, {-1, -1, -1}, {1, 1, 1}, 3);
  for (Eigen::Index i = 0; i < y.rows(); ++i) y.row(i) *= (0.3 + 0.4 * (i % 5) / 4.0) / y.row(i).norm();
  sphere.values_and_gradients(y, F0, g0);
  double err[2];
  for (int k = 0; k < 2; ++k) {
    SdfFeatureSampler(0.01 / (1 << k)).sample(sphere, y, F, g);
    EXPECT_LT((F - F0).cwiseAbs().maxCoeff(), 1e-15);
    err[k] = (g - g0).cwiseAbs().maxCoeff();
  }
  EXPECT_LT(err[0], 0.01 * 0.01 / (0.3 * 0.3));
  EXPECT_NEAR(err[0] / err[1], 4.0, 0.2);
}

// The axis of the funnel's hole is its SDF's medial line: the exact gradient's radial part changes
// sign across it (and its derivative grows like 1 / rho), while the stencil's stays continuous with
// a slope bounded by 1 / h.
TEST(SdfFeatureSampler, IsContinuousAcrossTheAxisOfAHole) {
  const sdf::SdfPtr s = funnel();
  const double h = 0.005, z = -0.1 - 0.02;  // 2 cm under the hole
  Points x(2, 3);
  x << -1e-6, 0.0, z, 1e-6, 0.0, z;
  Eigen::VectorXd F;
  Points exact, stencil;
  s->values_and_gradients(x, F, exact);
  EXPECT_GT(std::abs(exact(0, 0) - exact(1, 0)), 0.5) << "the exact gradient jumps across the axis";
  SdfFeatureSampler(h).sample(*s, x, F, stencil);
  EXPECT_LE((stencil.row(0) - stencil.row(1)).norm(), 2e-6 * std::sqrt(3.0) / h);
  // On either side, |g| <= 1 (F is 1-Lipschitz).
  const Points y = random_points(300, {-0.1, -0.1, -0.3}, {0.1, 0.1, 0.3}, 4);
  SdfFeatureSampler(h).sample(*s, y, F, stencil);
  EXPECT_LE(stencil.rowwise().lpNorm<Eigen::Infinity>().maxCoeff(), 1.0 + 1e-12);
}

TEST(SdfFeatureSampler, VjpMatchesFiniteDifferences) {
  // A translated funnel: its parameters R, H, r1, r2 and the translation, points in and around its hole.
  const auto s = std::make_shared<sdf::Transform>(funnel(), Eigen::Vector3d(0.0, 0.0, 0.25), Eigen::Vector3d::UnitZ(),
                                                  0.0, 1.0);
  const Eigen::VectorXd theta = s->param_values();
  const Eigen::Index n = 40;
  const Points x0 = random_points(n, {-0.2, -0.2, 0.05}, {0.2, 0.2, 0.45}, 5);
  const std::vector<int> which = {s->param_index("r1"), s->param_index("r2"), s->param_index("transform.translate_z")};
  SdfFeatureSampler sampler(0.005);
  const Eigen::Index k = static_cast<Eigen::Index>(which.size());
  Eigen::VectorXd at(3 * n + k);
  at.head(3 * n) = Eigen::Map<const Eigen::VectorXd>(x0.data(), 3 * n);
  at.tail(k) = theta(which);
  const auto unpack = [&](const Eigen::VectorXd& v) {
    Points x(n, 3);
    Eigen::Map<Eigen::VectorXd>(x.data(), 3 * n) = v.head(3 * n);
    Eigen::VectorXd t = theta;
    t(which) = v.tail(k);
    s->set_params(t);
    return x;
  };
  const ad::GradcheckFunction f = [&](const Eigen::VectorXd& v) {
    const Points x = unpack(v);
    Eigen::VectorXd F;
    Points g;
    sampler.sample(*s, x, F, g);
    Eigen::VectorXd out(4 * n);
    out.head(n) = F;
    out.tail(3 * n) = Eigen::Map<const Eigen::VectorXd>(g.data(), 3 * n);
    return out;
  };
  const ad::GradcheckVjp vjp = [&](const Eigen::VectorXd& v, const Eigen::VectorXd& w) {
    const Points x = unpack(v);
    const Eigen::VectorXd dF = w.head(n);
    Points dg(n, 3);
    Eigen::Map<Eigen::VectorXd>(dg.data(), 3 * n) = w.tail(3 * n);
    Points dx = Points::Constant(n, 3, 0.5);  // adds: start from a known value
    Eigen::VectorXd dtheta = Eigen::VectorXd::Constant(k, 0.25);
    sampler.vjp(*s, x, dF, dg, &dx, &dtheta, which);
    Eigen::VectorXd out(3 * n + k);
    out.head(3 * n) = Eigen::Map<const Eigen::VectorXd>(dx.data(), 3 * n).array() - 0.5;
    out.tail(k) = dtheta.array() - 0.25;
    return out;
  };
  ad::GradcheckOptions options;
  options.rel_step = 1e-7;
  ad::test::expect_vjp_matches_fd(f, vjp, at, options, 1e-6);
  unpack(at);
}

TEST(SdfFeatureSampler, RefusesANegativeOrNonFiniteStencil) {
  for (const double h : {-1e-3, std::nan(""), std::numeric_limits<double>::infinity()}) {
    EXPECT_THROW(SdfFeatureSampler{h}, Error) << h;
  }
}

}  // namespace
}  // namespace surfsup::model
