// SPlisHSPlasH's volume map (one boundary sample): the plane volume equals a brute-force ball
// integral; nodes and samples follow the plane profile for a tilted wall, psi = 0 inside the
// solid and beyond the support; a flat wall holds a full first layer about 1.9 r off; the shared
// fine lattice gives the direct quadrature's map, a neural SDF's batches the point-wise map; a
// container edge counts both walls; the cache
// keeps one map per surface and model.
#include <gtest/gtest.h>

#include <numbers>
#include <random>

#include "sdf/neural_sdf.h"
#include "sdf/primitives.h"
#include "sdf/transform.h"
#include "sph/sample_volume_map.h"
#include "sph/volume_map.h"
#include "tests/sph/point_by_point.h"

namespace surfsup::sph {
namespace {

constexpr double kR = 0.025, kH = 4 * kR;
const sdf::Aabb kDomain{Eigen::Vector3d(-0.5, -0.5, -0.5), Eigen::Vector3d(0.5, 0.5, 0.5)};

// 0.8 times the integral over the ball |s| < h of gamma(phi + s_z), by a midpoint sum on a cubic
// lattice of spacing h / 40 (independent of the map's 1-D table).
double ball_reference(double phi) {
  const CubicKernel k(kH);
  const int m = 40;
  const double step = kH / m;
  double sum = 0.0;
  for (int a = -m; a < m; ++a)
    for (int b = -m; b < m; ++b)
      for (int c = -m; c < m; ++c) {
        const Eigen::Vector3d s = step * Eigen::Vector3d(a + 0.5, b + 0.5, c + 0.5);
        if (s.norm() >= kH) continue;
        const double F = phi + s.z();
        sum += F <= 0.0 ? 1.0 : (F < kH ? k.w(F) / k.w_zero() : 0.0);
      }
  return 0.8 * sum * step * step * step;
}

double full_volume() { return 0.8 * 4.0 / 3.0 * std::numbers::pi * kH * kH * kH; }

// psi of a flat wall at distance F (the definition in sph/sample_volume_map.h).
double wall_psi(const SampleVolumeMap& map, double F) {
  const CubicKernel k(kH);
  return map.plane_volume(F) * k.w(std::max(F + 0.5 * kR, 2 * kR));
}

TEST(SampleVolumeMap, PlaneVolumeMatchesABruteForceBallIntegral) {
  const SampleVolumeMap map(std::make_shared<sdf::Plane>(Eigen::Vector3d::UnitZ(), 0.0), kDomain, kR, kR);
  EXPECT_NEAR(map.plane_volume(-kH), full_volume(), 1e-9 * full_volume());
  EXPECT_EQ(map.plane_volume(2 * kH), 0.0);
  for (double phi : {-0.08, -0.03, 0.0, 0.02, 0.05, 0.1, 0.15})
    EXPECT_NEAR(map.plane_volume(phi), ball_reference(phi), 2e-3 * full_volume()) << phi;
}

TEST(SampleVolumeMap, TiltedWallSamplesFollowThePlaneProfile) {
  const Eigen::Vector3d n = Eigen::Vector3d(0.3, -0.2, 1.0).normalized();
  const SampleVolumeMap map(std::make_shared<sdf::Plane>(Eigen::Vector3d(0.3, -0.2, 1.0), -0.1), kDomain, kR, kR);
  const CubicKernel k(kH);
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-0.35, 0.35);
  int inside = 0, near = 0;
  for (int t = 0; t < 2000; ++t) {
    const Eigen::Vector3d x(u(rng), u(rng), u(rng));
    const double F = n.dot(x) + 0.1;
    BoundarySample s;
    const bool hit = map.sample(x, s);
    if (F <= -1e-3 || F >= kH + 1e-3) {
      EXPECT_FALSE(hit) << F;  // inside the solid or beyond the support: no boundary sample
      inside += F <= 0.0;
      continue;
    }
    if (F < 1e-3 || F > 3.5 * kR - 1e-3) continue;
    ASSERT_TRUE(hit) << F;
    ++near;
    const double d = std::max(F + 0.5 * kR, 2 * kR), V = map.plane_volume(F);
    EXPECT_NEAR(map.volume(x), V, 2e-3 * full_volume()) << F;  // spline interpolation at spacing h / 4
    EXPECT_NEAR(s.psi, V * k.w(d), 2e-2) << F;
    EXPECT_LT((s.grad_psi - V * k.dw(d) * n).norm(), 0.02 * std::abs(V * k.dw(2 * kR)) + 1e-9) << F;
    EXPECT_LT(s.grad_psi.dot(n), 0.0) << "the gradient points into the solid";
  }
  EXPECT_GT(inside, 100);
  EXPECT_GT(near, 100);
}

TEST(SampleVolumeMap, FlatWallHoldsAFullFirstLayerAboutTwoRadiiOff) {
  const SampleVolumeMap map(std::make_shared<sdf::Plane>(Eigen::Vector3d::UnitZ(), 0.0), kDomain, kR, kR);
  // A particle with half its support filled with fluid needs psi = 1/2; psi falls monotonically.
  double prev = 1e9, root = -1.0;
  for (double F = 0.01 * kR; F < 3.5 * kR; F += 0.01 * kR) {
    const double p = wall_psi(map, F);
    EXPECT_LE(p, prev + 1e-12) << F;
    if (root < 0.0 && p < 0.5) root = F;
    prev = p;
  }
  EXPECT_GT(root, 1.8 * kR);
  EXPECT_LT(root, 1.95 * kR);
  EXPECT_GT(wall_psi(map, 1.5 * kR), 1.0);    // closer than 1.5 r the wall outweighs a full kernel of fluid
  EXPECT_NEAR(wall_psi(map, 3.5 * kR), 0.0, 1e-12);  // the sample is beyond the kernel
}

TEST(SampleVolumeMap, SharedLatticeMatchesTheDirectQuadrature) {
  const auto torus = std::make_shared<sdf::Transform>(std::make_shared<sdf::Torus>(0.2, 0.07), Eigen::Vector3d(0.02, -0.03, 0.05),
                                                      Eigen::Vector3d(0.3, -0.5, 0.8), 0.7, 1.0);
  const SampleVolumeMap shared(torus, kDomain, kR, kR), direct(torus, kDomain, kR, kR, MapQuadrature::kDirect);
  EXPECT_TRUE(shared.shared_lattice());
  EXPECT_FALSE(direct.shared_lattice());
  EXPECT_EQ(shared.integrated_nodes(), direct.integrated_nodes());
  EXPECT_GT(shared.integrated_nodes(), 1000);
  std::mt19937_64 rng(9);
  std::uniform_real_distribution<double> u(-0.3, 0.3);
  for (int t = 0; t < 300; ++t) {
    const Eigen::Vector3d x(u(rng), u(rng), u(rng));
    EXPECT_NEAR(shared.volume(x), direct.volume(x), 1e-12 * full_volume());  // the same points up to rounding
  }
}

TEST(SampleVolumeMap, NeuralSurfacesAreMappedFromBatchesWithTheSameValues) {
  const auto neural = small_neural_sdf();
  ASSERT_TRUE(neural->prefers_batches());
  const auto slow = std::make_shared<PointByPoint>(neural);
  const SampleVolumeMap a(neural, kDomain, kR, kR), b(slow, kDomain, kR, kR);
  ASSERT_TRUE(a.shared_lattice());
  EXPECT_EQ(a.integrated_nodes(), b.integrated_nodes());
  std::mt19937_64 rng(4);
  std::uniform_real_distribution<double> u(-0.3, 0.3);
  int hits = 0;
  for (int t = 0; t < 400; ++t) {
    const Eigen::Vector3d x(u(rng), u(rng), u(rng));
    EXPECT_NEAR(a.volume(x), b.volume(x), 1e-9 * full_volume());
    BoundarySample sa, sb;
    const bool ha = a.sample(x, sa), hb = b.sample(x, sb);
    ASSERT_EQ(ha, hb);
    if (!ha) continue;
    ++hits;
    EXPECT_NEAR(sa.psi, sb.psi, 1e-9);
    EXPECT_LT((sa.grad_psi - sb.grad_psi).norm(), 1e-7);
  }
  EXPECT_GT(hits, 20);
}

TEST(SampleVolumeMap, ContainerEdgeCountsBothWalls) {
  const SampleVolumeMap map(std::make_shared<sdf::Container>(kDomain.lo, kDomain.hi), kDomain, kR, kR);
  // 3 cm from the x wall, and 3.5 cm from the y wall too (an edge) or far from it (a face).
  const double edge = map.volume(Eigen::Vector3d(0.47, 0.465, 0.0)), face = map.volume(Eigen::Vector3d(0.47, 0.0, 0.0));
  EXPECT_NEAR(face, map.plane_volume(0.03), 2e-3 * full_volume());
  // Both walls minus their overlap (the quarter-space both layers cover, a large part of the ball
  // this close to the edge): measured 1.38 face.
  EXPECT_GT(edge, 1.25 * face);
  EXPECT_LT(edge, 2.0 * face);
  BoundarySample s;
  ASSERT_TRUE(map.sample(Eigen::Vector3d(0.47, 0.465, 0.0), s));
  EXPECT_GT(s.grad_psi.x(), 0.0);  // towards the nearer (x) wall, into the solid
}

TEST(SampleVolumeMap, CacheKeepsOneMapPerSurfaceAndModel) {
  auto a = std::make_shared<sdf::Sphere>(0.2);
  auto b = std::make_shared<sdf::Sphere>(0.2);  // equal TOML: the same map
  const auto ma = cached_sample_volume_map(a, kDomain, kR, 0.05), mb = cached_sample_volume_map(b, kDomain, kR, 0.05);
  EXPECT_EQ(ma.get(), mb.get());
  EXPECT_NE(cached_sample_volume_map(std::make_shared<sdf::Sphere>(0.21), kDomain, kR, 0.05).get(), ma.get());
  EXPECT_NE(static_cast<const void*>(cached_volume_map(a, kDomain, CubicKernel(kH), 0.05, 0.0).get()),
            static_cast<const void*>(ma.get()));
}

}  // namespace
}  // namespace surfsup::sph
