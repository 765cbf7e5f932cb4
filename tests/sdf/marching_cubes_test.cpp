// Marching cubes: manifoldness, orientation, topology and volume on analytic shapes, every
// corner configuration and random fields.
#include "sdf/marching_cubes.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <cmath>
#include <map>
#include <numbers>
#include <random>
#include <set>
#include <utility>
#include <vector>

#include "core/error.h"

namespace surfsup::sdf {
namespace {

struct Sphere : SdfNode<Sphere> {
  Eigen::Vector3d c;
  double r;
  Sphere(Eigen::Vector3d c_, double r_) : c(std::move(c_)), r(r_) {}
  template <class T>
  T f(const Vec3<T>& p, int) const {
    return norm3(T(p(0) - cst<T>(c(0))), T(p(1) - cst<T>(c(1))), T(p(2) - cst<T>(c(2)))) - cst<T>(r);
  }
  std::string type() const override { return "test_sphere"; }
  Exactness exactness() const override { return Exactness::kExact; }
  toml::table to_toml() const override { return {}; }
};

struct Torus : SdfNode<Torus> {
  double R, r;
  Torus(double R_, double r_) : R(R_), r(r_) {}
  template <class T>
  T f(const Vec3<T>& p, int) const {
    T q = norm2(p(0), p(1)) - cst<T>(R);
    return norm2(q, p(2)) - cst<T>(r);
  }
  std::string type() const override { return "test_torus"; }
  Exactness exactness() const override { return Exactness::kExact; }
  toml::table to_toml() const override { return {}; }
};

struct Box : SdfNode<Box> {
  double h;
  explicit Box(double h_) : h(h_) {}
  template <class T>
  T f(const Vec3<T>& p, int) const {
    Vec3<T> d;
    for (int k = 0; k < 3; ++k) d(k) = sabs(p(k)) - cst<T>(h);
    T outside = norm3(smax(d(0), cst<T>(0.0)), smax(d(1), cst<T>(0.0)), smax(d(2), cst<T>(0.0)));
    return outside + smin(smax(d(0), smax(d(1), d(2))), cst<T>(0.0));
  }
  std::string type() const override { return "test_box"; }
  Exactness exactness() const override { return Exactness::kExact; }
  toml::table to_toml() const override { return {}; }
};

struct MeshStats {
  int bad_directed = 0;     // directed edges appearing != 1 times, or without their reverse
  int bad_vertices = 0;     // referenced vertices whose one-ring is not a single cycle
  int unreferenced = 0;     // vertices used by no face
  long euler = 0;           // V - E + F
  double volume = 0.0;      // divergence theorem, positive for outward normals
};

MeshStats analyse(const io::TriangleMesh& m) {
  MeshStats s;
  std::map<std::pair<int, int>, int> directed;
  const Eigen::Index F = m.faces.rows();
  for (Eigen::Index f = 0; f < F; ++f)
    for (int e = 0; e < 3; ++e) ++directed[{m.faces(f, e), m.faces(f, (e + 1) % 3)}];
  for (const auto& [e, n] : directed) {
    auto rev = directed.find({e.second, e.first});
    if (n != 1 || rev == directed.end() || rev->second != 1) ++s.bad_directed;
  }
  // One-ring: for vertex v, each incident face (v, a, b) gives the link edge a -> b; a manifold
  // vertex's link edges form one directed cycle.
  std::vector<std::map<int, int>> link(static_cast<std::size_t>(m.vertices.rows()));
  for (Eigen::Index f = 0; f < F; ++f)
    for (int e = 0; e < 3; ++e) {
      auto& l = link[static_cast<std::size_t>(m.faces(f, e))];
      const int a = m.faces(f, (e + 1) % 3), b = m.faces(f, (e + 2) % 3);
      if (l.count(a)) l[a] = -1;  // a appears twice as a link start: not a manifold link
      else l[a] = b;
    }
  for (const auto& l : link) {
    if (l.empty()) {
      ++s.unreferenced;
      continue;
    }
    bool ok = true;
    for (const auto& [a, b] : l)
      if (b < 0 || !l.count(b)) ok = false;
    if (ok) {
      std::size_t steps = 0;
      int start = l.begin()->first, v = start;
      do {
        v = l.at(v);
        ++steps;
      } while (v != start && steps <= l.size());
      ok = v == start && steps == l.size();
    }
    if (!ok) ++s.bad_vertices;
  }
  const long V = m.vertices.rows() - s.unreferenced;
  const long E = static_cast<long>(directed.size()) / 2;
  s.euler = V - E + F;
  for (Eigen::Index f = 0; f < F; ++f) {
    Eigen::Vector3d a = m.vertices.row(m.faces(f, 0)), b = m.vertices.row(m.faces(f, 1)),
                    c = m.vertices.row(m.faces(f, 2));
    s.volume += a.dot(b.cross(c)) / 6.0;
  }
  return s;
}

TEST(MarchingCubes, TableCoversEveryConfiguration) {
  for (int c = 0; c < 256; ++c) {
    const auto& cs = detail::mc_case(c);
    if (c == 0 || c == 255) {
      EXPECT_EQ(cs.num_triangles, 0);
    } else {
      EXPECT_GT(cs.num_triangles, 0) << "config " << c;
    }
    // Complementary configurations produce the same number of crossing edges.
    std::set<int> edges;
    for (int t = 0; t < cs.num_triangles; ++t)
      for (int v = 0; v < 3; ++v) edges.insert(cs.tri[t][v]);
    int crossing = 0;
    for (int e = 0; e < 12; ++e)
      crossing += ((c >> detail::edge_corner(e, 0)) & 1) != ((c >> detail::edge_corner(e, 1)) & 1);
    EXPECT_EQ(static_cast<int>(edges.size()), crossing) << "config " << c;
  }
}

// Every configuration, embedded in a 4^3 grid whose outer nodes are outside: closed, oriented,
// manifold, positive volume.
TEST(MarchingCubes, EveryConfigurationIsClosedAndOriented) {
  for (int config = 1; config < 256; ++config) {
    ScalarGrid g;
    g.dims = Eigen::Vector3i(4, 4, 4);
    g.spacing = 1.0;
    g.values = Eigen::VectorXd::Ones(64);
    for (int c = 0; c < 8; ++c)
      if ((config >> c) & 1) g.values(g.index(1 + (c & 1), 1 + ((c >> 1) & 1), 1 + ((c >> 2) & 1))) = -1.0;
    const MeshStats s = analyse(marching_cubes(g));
    EXPECT_EQ(s.bad_directed, 0) << "config " << config;
    EXPECT_EQ(s.bad_vertices, 0) << "config " << config;
    EXPECT_GT(s.volume, 0.0) << "config " << config;
    EXPECT_EQ(s.euler % 2, 0) << "config " << config;
  }
}

TEST(MarchingCubes, RandomFieldsAreClosedAndOriented) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int trial = 0; trial < 40; ++trial) {
    ScalarGrid g;
    g.dims = Eigen::Vector3i(12, 11, 10);
    g.spacing = 0.1;
    g.origin = Eigen::Vector3d(-0.3, 0.2, 0.1);
    g.values.resize(g.num_nodes());
    for (int k = 0; k < 10; ++k)
      for (int j = 0; j < 11; ++j)
        for (int i = 0; i < 12; ++i) {
          const bool border = i == 0 || j == 0 || k == 0 || i == 11 || j == 10 || k == 9;
          // Some exact zeros (== iso counts as outside) to exercise the degenerate rule.
          double v = trial % 2 ? std::round(u(rng) * 2.0) / 2.0 : u(rng);
          g.values(g.index(i, j, k)) = border ? std::abs(v) : v;
        }
    const MeshStats s = analyse(marching_cubes(g));
    EXPECT_EQ(s.bad_directed, 0) << "trial " << trial;
    EXPECT_EQ(s.bad_vertices, 0) << "trial " << trial;
    EXPECT_EQ(s.unreferenced, 0) << "trial " << trial;
    EXPECT_EQ(s.euler % 2, 0) << "trial " << trial;
    EXPECT_GT(s.volume, 0.0) << "trial " << trial;
  }
}

TEST(MarchingCubes, SphereAt128IsAWatertightOrientedSphere) {
  const double r = 0.4;
  const Eigen::Vector3d c(0.02, -0.01, 0.03);
  Sphere sphere(c, r);
  const io::TriangleMesh m = mesh_sdf(sphere, Eigen::Vector3d::Constant(-0.5), Eigen::Vector3d::Constant(0.5), 128);
  ASSERT_GT(m.faces.rows(), 10000);
  const MeshStats s = analyse(m);
  EXPECT_EQ(s.bad_directed, 0);
  EXPECT_EQ(s.bad_vertices, 0);
  EXPECT_EQ(s.unreferenced, 0);
  EXPECT_EQ(s.euler, 2);
  const double exact = 4.0 / 3.0 * std::numbers::pi * r * r * r;
  const double rel = std::abs(s.volume - exact) / exact;
  std::printf("sphere r=%.2f res 128: V=%ld F=%ld volume %.6f exact %.6f rel err %.2e\n", r,
              static_cast<long>(m.vertices.rows()), static_cast<long>(m.faces.rows()), s.volume, exact, rel);
  EXPECT_LT(rel, 0.01);
  // Vertices on the sphere (linear interpolation error ~ h^2 / r) and normals pointing away from c.
  double max_dev = 0.0, weighted = 0.0, area = 0.0;
  int inward = 0;
  for (Eigen::Index i = 0; i < m.vertices.rows(); ++i)
    max_dev = std::max(max_dev, std::abs((m.vertices.row(i).transpose() - c).norm() - r));
  for (Eigen::Index f = 0; f < m.faces.rows(); ++f) {
    Eigen::Vector3d a = m.vertices.row(m.faces(f, 0)), b = m.vertices.row(m.faces(f, 1)),
                    d = m.vertices.row(m.faces(f, 2));
    Eigen::Vector3d n = (b - a).cross(d - a);
    Eigen::Vector3d radial = ((a + b + d) / 3.0 - c).normalized();
    weighted += n.dot(radial) * 0.5;
    area += 0.5 * n.norm();
    if (n.dot(radial) <= 0.0) ++inward;
  }
  std::printf("  max |dist - r| of vertices %.2e (h = %.2e), area-weighted n.radial %.6f, inward faces %d\n",
              max_dev, 1.0 / 128, weighted / area, inward);
  EXPECT_LT(max_dev, 0.1 / 128);
  EXPECT_GT(weighted / area, 0.99);
  EXPECT_EQ(inward, 0);
}

TEST(MarchingCubes, TorusHasEulerCharacteristicZero) {
  Torus torus(0.3, 0.1);
  const io::TriangleMesh m = mesh_sdf(torus, Eigen::Vector3d(-0.45, -0.45, -0.15), Eigen::Vector3d(0.45, 0.45, 0.15), 96);
  const MeshStats s = analyse(m);
  EXPECT_EQ(s.bad_directed, 0);
  EXPECT_EQ(s.bad_vertices, 0);
  EXPECT_EQ(s.euler, 0);
  const double exact = 2.0 * std::numbers::pi * std::numbers::pi * 0.3 * 0.1 * 0.1;
  EXPECT_NEAR(s.volume, exact, 0.01 * exact);
}

TEST(MarchingCubes, BoxWithNodesExactlyOnTheSurfaceStaysManifold) {
  // Spacing 1/32: the box faces at +-0.25 = +-8 h pass exactly through grid nodes (F == 0 there).
  Box box(0.25);
  const io::TriangleMesh m = mesh_sdf(box, Eigen::Vector3d::Constant(-0.5), Eigen::Vector3d::Constant(0.5), 32);
  int on_surface = 0;
  const Eigen::Vector3d lo = Eigen::Vector3d::Constant(-0.5 - 1.0 / 32), hi = Eigen::Vector3d::Constant(0.5 + 1.0 / 32);
  ScalarGrid g = grid_layout(lo, hi, 1.0 / 32);
  sample_values(box, g);
  for (Eigen::Index n = 0; n < g.num_nodes(); ++n) on_surface += g.values(n) == 0.0;
  EXPECT_GT(on_surface, 1000);
  const MeshStats s = analyse(m);
  EXPECT_EQ(s.bad_directed, 0);
  EXPECT_EQ(s.bad_vertices, 0);
  EXPECT_EQ(s.euler, 2);
  // Marching cubes chamfers the 12 box edges by one cell (legs h): volume 0.125 - 12 * 0.5 * (h^2 / 2).
  const double h = 1.0 / 32;
  EXPECT_NEAR(s.volume, 0.125 - 3.0 * h * h, h * h);
}

TEST(MarchingCubes, ShapeCutByTheBoxIsCapped) {
  Sphere sphere(Eigen::Vector3d::Zero(), 0.5);
  const io::TriangleMesh m = mesh_sdf(sphere, Eigen::Vector3d(-0.3, -0.6, -0.6), Eigen::Vector3d(0.6, 0.6, 0.6), 40);
  const MeshStats s = analyse(m);
  EXPECT_EQ(s.bad_directed, 0);
  EXPECT_EQ(s.euler, 2);
  EXPECT_LE(m.vertices.col(0).minCoeff(), -0.3);
  EXPECT_GE(m.vertices.col(0).minCoeff(), -0.3 - 1.2 / 40 * 1.01);  // cap one cell (h = 1.2 / 40) out
}

TEST(MarchingCubes, RejectsBadInput) {
  ScalarGrid g;
  g.dims = Eigen::Vector3i(3, 3, 3);
  g.spacing = 1.0;
  g.values = Eigen::VectorXd::Ones(27);
  g.values(13) = std::nan("");
  EXPECT_THROW(marching_cubes(g), Error);
  g.values.resize(5);
  EXPECT_THROW(marching_cubes(g), Error);
  Sphere sphere(Eigen::Vector3d::Zero(), 0.5);
  EXPECT_THROW(mesh_sdf(sphere, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), 10), Error);
  EXPECT_THROW(sample_grid(sphere, Eigen::Vector3d::Zero(), Eigen::Vector3d::Ones(), 0), Error);
}

TEST(ScalarGrid, SampleGridLayout) {
  Sphere sphere(Eigen::Vector3d::Zero(), 0.5);
  const ScalarGrid g = sample_grid(sphere, Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(2, 1, 0.5), 8);
  EXPECT_DOUBLE_EQ(g.spacing, 0.25);
  EXPECT_EQ(g.dims, Eigen::Vector3i(9, 5, 3));
  EXPECT_TRUE(g.origin.isApprox(Eigen::Vector3d::Zero()));
  EXPECT_NEAR(g.at(2, 1, 2), Eigen::Vector3d(0.5, 0.25, 0.5).norm() - 0.5, 1e-15);
}

}  // namespace
}  // namespace surfsup::sdf
