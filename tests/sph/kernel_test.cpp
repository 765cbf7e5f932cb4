// Cubic spline kernel: normalisation, gradient sign and consistency with dW/dr; neighbour search
// against brute force.
#include <gtest/gtest.h>

#include <algorithm>
#include <random>

#include "sph/kernel.h"
#include "sph/neighbor_search.h"

namespace surfsup::sph {
namespace {

TEST(CubicKernel, IntegratesToOne) {
  const CubicKernel k(0.1);
  // Radial integral 4 pi int_0^h W(r) r^2 dr (Simpson).
  const int n = 2000;
  double s = 0.0;
  for (int i = 0; i <= n; ++i) {
    const double r = 0.1 * i / n;
    s += (i == 0 || i == n ? 1 : (i % 2 ? 4 : 2)) * k.w(r) * r * r;
  }
  s *= 4.0 * 3.14159265358979323846 * (0.1 / n) / 3.0;
  EXPECT_NEAR(s, 1.0, 1e-6);
  EXPECT_EQ(k.w(0.1), 0.0);
  EXPECT_EQ(k.w(0.11), 0.0);
  EXPECT_GT(k.w(0.0999), 0.0);
}

TEST(CubicKernel, GradientPointsInwardAndMatchesFiniteDifferences) {
  const CubicKernel k(0.1);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-0.06, 0.06);
  for (int t = 0; t < 200; ++t) {
    const Eigen::Vector3d x(u(rng), u(rng), u(rng));
    if (x.norm() > 0.099 || x.norm() < 1e-3) continue;
    const Eigen::Vector3d g = k.grad(x);
    EXPECT_LT(g.dot(x), 0.0);
    for (int a = 0; a < 3; ++a) {
      const double e = 1e-6;
      Eigen::Vector3d p = x, m = x;
      p(a) += e;
      m(a) -= e;
      EXPECT_NEAR(g(a), (k.w(p.norm()) - k.w(m.norm())) / (2 * e), 1e-4 * k.w_zero() / 0.1);
    }
  }
  EXPECT_EQ(k.grad(Eigen::Vector3d::Zero()).norm(), 0.0);
}

TEST(NeighborSearch, MatchesBruteForce) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(0.0, 0.5);
  Positions x(1500, 3);
  for (Eigen::Index i = 0; i < x.rows(); ++i) x.row(i) << u(rng), u(rng), 2 * u(rng);
  NeighborSearch ns(0.06);
  ns.update(x);
  ASSERT_EQ(ns.num_particles(), 1500);
  std::int64_t total = 0;
  for (int i = 0; i < 1500; ++i) {
    std::vector<int> expect;
    for (int j = 0; j < 1500; ++j)
      if (j != i && (x.row(i) - x.row(j)).squaredNorm() < 0.06 * 0.06) expect.push_back(j);
    std::vector<int> got(ns.indices().begin() + ns.offsets()[i], ns.indices().begin() + ns.offsets()[i + 1]);
    std::sort(got.begin(), got.end());
    EXPECT_EQ(got, expect) << "particle " << i;
    total += static_cast<std::int64_t>(expect.size());
  }
  EXPECT_GT(total, 1500);
}

}  // namespace
}  // namespace surfsup::sph
