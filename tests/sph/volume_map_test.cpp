// Volume map of a plane against the exact 1-D integrals (cap volume); the wall distance makes
// V W reproduce the exact boundary density of a plane.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "sdf/primitives.h"
#include "sdf/transform.h"
#include "sph/volume_map.h"

namespace surfsup::sph {
namespace {

// Exact 1-D integral: the volume of {z < 0} within distance h of a point at height d is
// int_{-h}^{min(h, -d)...}; written as pi int_{-h}^{h} [d + s < 0] (h^2 - s^2) ds.
double cap_integral(double h, double d) {
  const double top = std::clamp(-d, -h, h);
  return std::numbers::pi * ((h * h * top - top * top * top / 3.0) - (-h * h * h + h * h * h / 3.0));
}

TEST(VolumeMap, PlaneMatchesExactIntegral) {
  const double h = 0.1, spacing = 0.025;
  auto plane = std::make_shared<sdf::Plane>(Eigen::Vector3d(0, 0, 1), 0.0);  // solid z < 0
  const sdf::Aabb domain{Eigen::Vector3d(-0.3, -0.3, 0.0), Eigen::Vector3d(0.3, 0.3, 0.4)};
  const VolumeMap map(plane, domain, h, spacing);
  const double ball = 4.0 / 3.0 * std::numbers::pi * h * h * h;
  for (double d : {0.0, 0.005, 0.0125, 0.025, 0.04, 0.05, 0.07, 0.09, 0.099, 0.12}) {
    VolumeMap::Sample s;
    ASSERT_TRUE(map.lookup(Eigen::Vector3d(0.013, -0.021, d), s));
    EXPECT_NEAR(s.volume, cap_integral(h, d), 0.005 * ball) << "d = " << d;
    EXPECT_NEAR(s.volume, WallDistance::plane_volume(h, d), 1e-12 + 0.005 * ball);
    EXPECT_NEAR(s.phi, d, 1e-12);
    EXPECT_NEAR(s.grad.z(), 1.0, 1e-12);
  }
  EXPECT_NEAR(cap_integral(h, 0.0), 0.5 * ball, 1e-15);
}

TEST(VolumeMap, TiltedPlaneAlsoMatches) {
  const double h = 0.1;
  const Eigen::Vector3d n = Eigen::Vector3d(0.3, -0.2, 1.0).normalized();
  auto plane = std::make_shared<sdf::Plane>(n, 0.0);
  const sdf::Aabb domain{Eigen::Vector3d(-0.3, -0.3, -0.2), Eigen::Vector3d(0.3, 0.3, 0.4)};
  const VolumeMap map(plane, domain, h, 0.025);
  const double ball = 4.0 / 3.0 * std::numbers::pi * h * h * h;
  for (double d : {0.01, 0.03, 0.06}) {
    VolumeMap::Sample s;
    ASSERT_TRUE(map.lookup(0.05 * Eigen::Vector3d(1, 1.5, 0) + d * n, s));  // n . (1, 1.5, 0) = 0
    EXPECT_NEAR(s.volume, cap_integral(h, d), 0.01 * ball) << "d = " << d;
  }
}

TEST(WallDistance, ReproducesPlaneDensity) {
  const CubicKernel k(0.1);
  const WallDistance s(k);
  EXPECT_NEAR(WallDistance::plane_density(k, 0.0), 0.5, 1e-6);
  double prev = 0.0;
  for (double d = 0.0; d < 0.095; d += 0.01) {
    const double want = WallDistance::plane_density(k, d);
    EXPECT_NEAR(WallDistance::plane_volume(0.1, d) * k.w(s(d)), want, 2e-3 * 0.5) << d;
    EXPECT_GE(s(d), prev);
    EXPECT_GT(s(d), d);
    prev = s(d);
  }
}

TEST(VolumeMap, CacheReturnsTheSameMap) {
  auto a = std::make_shared<sdf::Sphere>(0.2);
  auto b = std::make_shared<sdf::Sphere>(0.2);
  const sdf::Aabb domain{Eigen::Vector3d::Constant(-0.5), Eigen::Vector3d::Constant(0.5)};
  auto ma = cached_volume_map(a, domain, 0.1, 0.025);
  auto mb = cached_volume_map(b, domain, 0.1, 0.025);
  auto mc = cached_volume_map(std::make_shared<sdf::Sphere>(0.21), domain, 0.1, 0.025);
  EXPECT_EQ(ma.get(), mb.get());
  EXPECT_NE(ma.get(), mc.get());
  EXPECT_TRUE(ma->covers_solid());
}

}  // namespace
}  // namespace surfsup::sph
