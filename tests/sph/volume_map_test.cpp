// Volume maps: the boundary density psi of a plane equals the exact 1-D integral; psi and its
// gradient agree (finite differences) near curved solids and container corners; the shared fine
// lattice gives bitwise the direct quadrature's map with far fewer evaluations of F; the cache
// returns one map per surface.
#include <gtest/gtest.h>

#include <numbers>
#include <random>

#include "sdf/csg.h"
#include "sdf/neural_sdf.h"
#include "sdf/primitives.h"
#include "sdf/transform.h"
#include "sph/volume_map.h"
#include "tests/sph/point_by_point.h"

namespace surfsup::sph {
namespace {

const sdf::Aabb kDomain{Eigen::Vector3d(-0.5, -0.5, -0.5), Eigen::Vector3d(0.5, 0.5, 0.5)};

// Exact integral of W over the half-space {z < -d} by direct quadrature in z (independent of the
// PlaneIntegral table): int_{-h}^{-d} 2 pi int_{|z|}^h W(s) s ds dz.
double plane_reference(const CubicKernel& k, double d) {
  const double h = k.support();
  const int m = 4000;
  double sum = 0.0;
  for (int a = 0; a < m; ++a) {
    const double z = -h + (a + 0.5) * (h - d) / m;  // z from -h to -d
    double area = 0.0;
    const int q = 400;
    for (int b = 0; b < q; ++b) {
      const double s = std::abs(z) + (b + 0.5) * (h - std::abs(z)) / q;
      area += k.w(s) * s * (h - std::abs(z)) / q;
    }
    sum += 2 * std::numbers::pi * area * (h - d) / m;
  }
  return sum;
}

TEST(PlaneIntegral, MatchesTheExactOneDimensionalIntegral) {
  const CubicKernel k(0.1);
  const PlaneIntegral p(k);
  EXPECT_NEAR(p.psi(0.0), 0.5, 1e-9);
  EXPECT_DOUBLE_EQ(p.psi(-0.1), 1.0);
  EXPECT_DOUBLE_EQ(p.psi(0.1), 0.0);
  for (double d : {-0.07, -0.02, 0.01, 0.025, 0.05, 0.08}) EXPECT_NEAR(p.psi(d), plane_reference(k, d), 2e-6) << d;
  for (double d : {-0.06, 0.0, 0.03, 0.07}) {
    const double e = 1e-6;
    EXPECT_NEAR(p.dpsi(d), (p.psi(d + e) - p.psi(d - e)) / (2 * e), 1e-6) << d;
  }
}

TEST(VolumeMap, TiltedPlaneMatchesTheExactIntegral) {
  const CubicKernel k(0.1);
  const Eigen::Vector3d n = Eigen::Vector3d(0.3, -0.2, 1.0).normalized();
  auto plane = std::make_shared<sdf::Plane>(Eigen::Vector3d(0.3, -0.2, 1.0), -0.1);
  VolumeMap map(plane, kDomain, k, 0.025);
  const PlaneIntegral ref(k);
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-0.4, 0.4);
  int near = 0;
  for (int t = 0; t < 500; ++t) {
    const Eigen::Vector3d x(u(rng), u(rng), u(rng));
    const double d = n.dot(x) + 0.1;
    if (std::abs(d) > 0.1) continue;
    VolumeMap::Sample s;
    ASSERT_TRUE(map.sample(x, s)) << d;
    ++near;
    EXPECT_NEAR(s.psi, ref.psi(d), 6e-3) << d;  // spline interpolation at spacing h / 4
    EXPECT_LT((s.grad_psi - ref.dpsi(d) * n).norm(), 0.1 * 15.0) << d;  // |dpsi| <= 15 / m; the spline is weakest at d = 0, where psi has a C2 kink
  }
  EXPECT_GT(near, 50);
}

// psi of a sphere vs brute-force quadrature, and grad psi vs finite differences of psi.
TEST(VolumeMap, CurvedSolidAndItsGradientAreConsistent) {
  const CubicKernel k(0.1);
  auto sphere = std::make_shared<sdf::Sphere>(0.2);
  VolumeMap map(sphere, kDomain, k, 0.0125);
  EXPECT_GT(map.integrated_nodes(), 0);
  std::mt19937_64 rng(4);
  std::normal_distribution<double> nd;
  for (int t = 0; t < 40; ++t) {
    Eigen::Vector3d dir(nd(rng), nd(rng), nd(rng));
    dir.normalize();
    const double dist = 0.2 + 0.0 + 0.09 * (t % 10) / 10.0;  // 0 .. 0.09 outside the surface
    const Eigen::Vector3d x = dist * dir;
    VolumeMap::Sample s;
    ASSERT_TRUE(map.sample(x, s));
    // Reference: integral of W over the ball of radius 0.2 (fine lattice).
    double ref = 0.0;
    const double dl = 0.004;
    for (double a = -0.1; a <= 0.1; a += dl)
      for (double b = -0.1; b <= 0.1; b += dl)
        for (double c = -0.1; c <= 0.1; c += dl) {
          const Eigen::Vector3d y = x + Eigen::Vector3d(a, b, c);
          if (y.norm() < 0.2) ref += k.w((y - x).norm()) * dl * dl * dl;
        }
    EXPECT_NEAR(s.psi, ref, 0.01) << "at distance " << dist - 0.2;
    for (int a = 0; a < 3; ++a) {
      const double e = 1e-5;
      VolumeMap::Sample sp, sm;
      Eigen::Vector3d xp = x, xm = x;
      xp(a) += e;
      xm(a) -= e;
      map.sample(xp, sp);
      map.sample(xm, sm);
      EXPECT_NEAR(s.grad_psi(a), (sp.psi - sm.psi) / (2 * e), 1e-6 * (1 + s.grad_psi.norm()));
    }
  }
}

TEST(VolumeMap, ContainerCornerCountsBothWalls) {
  const CubicKernel k(0.1);
  auto box = std::make_shared<sdf::Container>(kDomain.lo, kDomain.hi);
  VolumeMap map(box, kDomain, k, 0.025);
  const PlaneIntegral ref(k);
  VolumeMap::Sample edge, face;
  // 3 cm from two walls at once (an edge) vs 3 cm from one wall.
  ASSERT_TRUE(map.sample(Eigen::Vector3d(0.47, 0.47, 0.0), edge));
  ASSERT_TRUE(map.sample(Eigen::Vector3d(0.47, 0.0, 0.0), face));
  EXPECT_NEAR(face.psi, ref.psi(0.03), 6e-3);
  // Two half-spaces minus their overlap: 2 psi(0.03) - (overlap > 0).
  EXPECT_GT(edge.psi, 1.5 * face.psi);
  EXPECT_LT(edge.psi, 2.0 * face.psi);
}

// Rotated and moved, as the datasets place them.
sdf::SdfPtr placed(sdf::SdfPtr s, const Eigen::Vector3d& at) {
  return std::make_shared<sdf::Transform>(std::move(s), at, Eigen::Vector3d(0.3, -0.5, 0.8), 0.7, 1.0);
}

TEST(VolumeMap, SharedLatticeGivesBitwiseTheDirectQuadrature) {
  const CubicKernel k(0.1);
  const double offset = 0.0125;  // the solver's: half a particle radius of 0.025 m
  const Eigen::Vector3d c(0.05, -0.03, 0.02);
  struct Case {
    const char* name;
    sdf::SdfPtr surface;
    double spacing;
  };
  const std::vector<Case> cases = {
      {"box", placed(std::make_shared<sdf::Box>(Eigen::Vector3d(0.2, 0.15, 0.25)), c), 0.025},
      {"cone", placed(std::make_shared<sdf::Cone>(0.15, 0.25), c), 0.025},
      {"torus", placed(std::make_shared<sdf::Torus>(0.15, 0.05), c), 0.025},
      {"union (a bound)",
       std::make_shared<sdf::Csg>(sdf::CsgOp::kUnion,
                                  std::vector<sdf::SdfPtr>{placed(std::make_shared<sdf::Sphere>(0.12), c),
                                                           placed(std::make_shared<sdf::Cylinder>(0.06, 0.3), -c)}),
       0.025},
      {"funnel (a bound)", placed(std::make_shared<sdf::Funnel>(0.3, 0.3, 0.25, 0.06), c), 0.025},
      {"container, spacing 4 lattice steps", std::make_shared<sdf::Container>(kDomain.lo, kDomain.hi), 0.05},
  };
  for (const Case& t : cases) {
    const VolumeMap shared(t.surface, kDomain, k, t.spacing, offset);
    const VolumeMap direct(t.surface, kDomain, k, t.spacing, offset, VolumeMap::Quadrature::kDirect);
    ASSERT_TRUE(shared.shared_lattice()) << t.name;
    EXPECT_FALSE(direct.shared_lattice()) << t.name;
    ASSERT_GT(direct.integrated_nodes(), 100) << t.name;
    EXPECT_EQ(shared.integrated_nodes(), direct.integrated_nodes()) << t.name;
    ASSERT_EQ(shared.node_values().size(), direct.node_values().size()) << t.name;
    std::size_t differ = 0, partial = 0;
    for (std::size_t i = 0; i < direct.node_values().size(); ++i) {
      differ += shared.node_values()[i] != direct.node_values()[i];
      partial += direct.node_values()[i] > 0.0 && direct.node_values()[i] < 1.0;
    }
    EXPECT_EQ(differ, 0u) << t.name;
    EXPECT_GT(partial, 100u) << t.name;  // the comparison covers the wall, not only 0 and 1
    // The point: most of the ball's points are decided by the tabulated F.
    EXPECT_LT(shared.quadrature_evaluations(), direct.quadrature_evaluations() / 4) << t.name;
  }
}

TEST(VolumeMap, NeuralSurfacesAreIntegratedFromBatchesWithTheSameMap) {
  const CubicKernel k(0.1);
  const auto neural = small_neural_sdf();
  ASSERT_TRUE(neural->prefers_batches());
  const sdf::SdfPtr placed_neural = placed(neural, Eigen::Vector3d(0.02, 0.0, -0.01));
  ASSERT_TRUE(placed_neural->prefers_batches());  // through the transform
  const auto slow = std::make_shared<PointByPoint>(neural);
  ASSERT_FALSE(slow->prefers_batches());
  const VolumeMap a(neural, kDomain, k, 0.025, 0.0125), b(slow, kDomain, k, 0.025, 0.0125);
  ASSERT_TRUE(a.shared_lattice());
  ASSERT_EQ(a.node_values().size(), b.node_values().size());
  double worst = 0;
  std::size_t partial = 0;
  for (std::size_t i = 0; i < a.node_values().size(); ++i) {
    worst = std::max(worst, std::abs(a.node_values()[i] - b.node_values()[i]));
    partial += b.node_values()[i] > 0.0 && b.node_values()[i] < 1.0;
  }
  EXPECT_LT(worst, 1e-9);
  EXPECT_GT(partial, 100u);
  EXPECT_EQ(a.quadrature_evaluations(), 0);  // every undecided ball point read from the lattice
}

TEST(VolumeMap, SpacingThatIsNoMultipleOfTheLatticeFallsBackToDirectQuadrature) {
  const CubicKernel k(0.1);
  auto sphere = std::make_shared<sdf::Sphere>(0.15);
  const VolumeMap map(sphere, kDomain, k, 0.03);  // 2.4 lattice steps of h / 8
  EXPECT_FALSE(map.shared_lattice());
  const VolumeMap direct(sphere, kDomain, k, 0.03, 0.0, VolumeMap::Quadrature::kDirect);
  EXPECT_EQ(map.node_values(), direct.node_values());
  EXPECT_EQ(map.quadrature_evaluations(), direct.quadrature_evaluations());
}

TEST(VolumeMap, CacheReturnsOneMapPerSurface) {
  const CubicKernel k(0.1);
  auto a = std::make_shared<sdf::Sphere>(0.2);
  auto b = std::make_shared<sdf::Sphere>(0.2);
  auto ma = cached_volume_map(a, kDomain, k, 0.025, 0.0);
  auto mb = cached_volume_map(b, kDomain, k, 0.025, 0.0);
  auto mc = cached_volume_map(std::make_shared<sdf::Sphere>(0.21), kDomain, k, 0.025, 0.0);
  EXPECT_EQ(ma.get(), mb.get());
  EXPECT_NE(ma.get(), mc.get());
}

TEST(VolumeMap, CacheKeepsTheMapEveryLookupUses) {
  // A dataset's container map is looked up by every scene, between maps used once. The cylinder's
  // TOML text ("height = ...") sorts before the spheres' ("radius = ..."), so evicting by key order
  // would drop it.
  const CubicKernel k(0.1);
  auto cylinder = std::make_shared<sdf::Cylinder>(0.1, 0.2);
  const auto first = cached_volume_map(cylinder, kDomain, k, 0.05, 0.0);
  std::shared_ptr<const VolumeMap> sphere0;
  for (int i = 0; i < 20; ++i) {
    const auto m = cached_volume_map(std::make_shared<sdf::Sphere>(0.1 + 0.005 * i), kDomain, k, 0.05, 0.0);
    if (i == 0) sphere0 = m;
    EXPECT_EQ(cached_volume_map(cylinder, kDomain, k, 0.05, 0.0).get(), first.get()) << i;
  }
  // The least recently used, the first sphere's, is gone: its map is built anew.
  EXPECT_NE(cached_volume_map(std::make_shared<sdf::Sphere>(0.1), kDomain, k, 0.05, 0.0).get(), sphere0.get());
}

}  // namespace
}  // namespace surfsup::sph
