// The inward-weighted residual loss (model/inward_loss.h).
#include <gtest/gtest.h>

#include <random>

#include "model/inward_loss.h"

namespace surfsup::model {
namespace {

double loss_of(const Eigen::Vector3d& r, double w, const Eigen::Vector3d& u, double extra, double c) {
  double l = 0;
  add_inward_weighted_loss(r, w, u, extra, c, &l, nullptr);
  return l;
}

TEST(InwardLoss, InwardResidualCostsExtraTimesMoreAlongTheNormalOnly) {
  const Eigen::Vector3d up(0, 0, 1);
  // w = 3, extra = 4, c = 0.5: into the surface 0.5 * 3 * (4 + 4 * 4), away 0.5 * 3 * 4, along it
  // 0.5 * 3 * 1 either way.
  EXPECT_DOUBLE_EQ(loss_of({0, 0, -2}, 3.0, up, 4.0, 0.5), 30.0);
  EXPECT_DOUBLE_EQ(loss_of({0, 0, 2}, 3.0, up, 4.0, 0.5), 6.0);
  EXPECT_DOUBLE_EQ(loss_of({1, 0, 0}, 3.0, up, 4.0, 0.5), 1.5);
  // No surface direction: the plain loss.
  EXPECT_DOUBLE_EQ(loss_of({0, 0, -2}, 3.0, Eigen::Vector3d::Zero(), 4.0, 0.5), 6.0);
  // The loss adds to what is there.
  double l = 10.0;
  add_inward_weighted_loss({0, 0, -2}, 3.0, up, 4.0, 0.5, &l, nullptr);
  EXPECT_DOUBLE_EQ(l, 40.0);
}

TEST(InwardLoss, WithoutExtraItIsThePlainWeightedLossBitForBit) {
  std::mt19937_64 rng(3);
  std::normal_distribution<double> n(0.0, 1.0);
  for (int k = 0; k < 100; ++k) {
    const Eigen::Vector3d r(n(rng), n(rng), n(rng)), u = Eigen::Vector3d(n(rng), n(rng), n(rng)).normalized();
    const double w = 20.0, c = 1.0 / 3000.0;
    double plain = 0.25, got = 0.25;
    for (int d = 0; d < 3; ++d) plain += w * r[d] * r[d] * c;
    Eigen::Vector3d g;
    add_inward_weighted_loss(r, w, u, 0.0, c, &got, &g);
    EXPECT_EQ(got, plain);
    for (int d = 0; d < 3; ++d) EXPECT_EQ(g[d], 2.0 * w * r[d] * c);
  }
}

TEST(InwardLoss, GradientMatchesCentralDifferences) {
  std::mt19937_64 rng(5);
  std::normal_distribution<double> n(0.0, 1.0);
  int inward = 0;
  for (int k = 0; k < 200; ++k) {
    const Eigen::Vector3d r(n(rng), n(rng), n(rng)), u = Eigen::Vector3d(n(rng), n(rng), n(rng)).normalized();
    if (std::abs(r.dot(u)) < 1e-3) continue;  // the hinge's kink in the second derivative
    inward += r.dot(u) < 0;
    const double w = 7.0, extra = 9.0, c = 0.3, h = 1e-6;
    double l = 0;
    Eigen::Vector3d g;
    add_inward_weighted_loss(r, w, u, extra, c, &l, &g);
    for (int d = 0; d < 3; ++d) {
      Eigen::Vector3d rp = r, rm = r;
      rp[d] += h;
      rm[d] -= h;
      const double fd = (loss_of(rp, w, u, extra, c) - loss_of(rm, w, u, extra, c)) / (2 * h);
      EXPECT_NEAR(g[d], fd, 1e-7 * (1 + std::abs(fd)));
    }
  }
  EXPECT_GT(inward, 50);  // both sides of the hinge were checked
}

TEST(InwardLoss, DirectionFlagsResidualsIntoTheSurfaceInPhysicalUnits) {
  // With anisotropic acc_std the normalised residual r maps to the physical e = sigma . r; r . u
  // must have the sign of e . n and u must be a unit vector.
  std::mt19937_64 rng(7);
  std::normal_distribution<double> n(0.0, 1.0);
  const Eigen::Vector3d sigma(1e-4, 3e-4, 2e-5);
  for (int k = 0; k < 200; ++k) {
    const Eigen::Vector3d grad_F = Eigen::Vector3d(n(rng), n(rng), n(rng)).normalized();
    const Eigen::Vector3d r(n(rng), n(rng), n(rng));
    const Eigen::Vector3d u = inward_direction(grad_F, sigma);
    EXPECT_NEAR(u.norm(), 1.0, 1e-12);
    const double physical = sigma.cwiseProduct(r).dot(grad_F);
    if (std::abs(physical) > 1e-9) {
      EXPECT_EQ(r.dot(u) < 0, physical < 0);
    }
  }
  EXPECT_EQ(inward_direction(Eigen::Vector3d::Zero(), sigma), Eigen::Vector3d::Zero());
}

}  // namespace
}  // namespace surfsup::model
