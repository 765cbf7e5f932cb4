// MeshDistance: BVH closest points vs brute force, pseudo-normal signs, closedness checks.
#include "sdf/mesh_distance.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <map>
#include <random>

#include "core/error.h"
#include "sdf/marching_cubes.h"

namespace surfsup::sdf {
namespace {

// Icosphere of radius r: icosahedron subdivided `levels` times, vertices projected on the sphere.
io::TriangleMesh icosphere(double r, int levels) {
  const double t = (1.0 + std::sqrt(5.0)) / 2.0;
  std::vector<Eigen::Vector3d> v = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0}, {0, -1, t}, {0, 1, t},
                                    {0, -1, -t}, {0, 1, -t}, {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
  std::vector<Eigen::Vector3i> f = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                                    {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                                    {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                                    {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
  for (auto& p : v) p.normalize();
  for (int l = 0; l < levels; ++l) {
    std::map<std::pair<int, int>, int> mid;
    auto midpoint = [&](int a, int b) {
      auto key = std::minmax(a, b);
      auto it = mid.find(key);
      if (it != mid.end()) return it->second;
      v.push_back((v[static_cast<std::size_t>(a)] + v[static_cast<std::size_t>(b)]).normalized());
      return mid[key] = static_cast<int>(v.size()) - 1;
    };
    std::vector<Eigen::Vector3i> g;
    for (const auto& tri : f) {
      const int a = midpoint(tri(0), tri(1)), b = midpoint(tri(1), tri(2)), c = midpoint(tri(2), tri(0));
      g.push_back({tri(0), a, c});
      g.push_back({tri(1), b, a});
      g.push_back({tri(2), c, b});
      g.push_back({a, b, c});
    }
    f = g;
  }
  io::TriangleMesh m;
  m.vertices.resize(static_cast<Eigen::Index>(v.size()), 3);
  m.faces.resize(static_cast<Eigen::Index>(f.size()), 3);
  for (std::size_t i = 0; i < v.size(); ++i) m.vertices.row(static_cast<Eigen::Index>(i)) = r * v[i].transpose();
  for (std::size_t i = 0; i < f.size(); ++i) m.faces.row(static_cast<Eigen::Index>(i)) = f[i].transpose();
  return m;
}

// Independent point-triangle distance: projection into the plane if inside, else the nearest
// of the three segments.
double brute_triangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                      const Eigen::Vector3d& c) {
  const Eigen::Vector3d n = (b - a).cross(c - a).normalized();
  const Eigen::Vector3d q = p - n * (p - a).dot(n);
  const bool inside = (b - a).cross(q - a).dot(n) >= 0 && (c - b).cross(q - b).dot(n) >= 0 &&
                      (a - c).cross(q - c).dot(n) >= 0;
  if (inside) return (p - q).norm();
  auto seg = [&](const Eigen::Vector3d& u, const Eigen::Vector3d& w) {
    const double s = std::clamp((p - u).dot(w - u) / (w - u).squaredNorm(), 0.0, 1.0);
    return (p - (u + s * (w - u))).norm();
  };
  return std::min({seg(a, b), seg(b, c), seg(c, a)});
}

double brute_distance(const io::TriangleMesh& m, const Eigen::Vector3d& p) {
  double best = 1e300;
  for (Eigen::Index f = 0; f < m.faces.rows(); ++f)
    best = std::min(best, brute_triangle(p, m.vertices.row(m.faces(f, 0)), m.vertices.row(m.faces(f, 1)),
                                         m.vertices.row(m.faces(f, 2))));
  return best;
}

// The icosphere is convex: p is inside iff it is behind every face plane.
bool convex_inside(const io::TriangleMesh& m, const Eigen::Vector3d& p) {
  for (Eigen::Index f = 0; f < m.faces.rows(); ++f) {
    const Eigen::Vector3d a = m.vertices.row(m.faces(f, 0)), b = m.vertices.row(m.faces(f, 1)),
                          c = m.vertices.row(m.faces(f, 2));
    if ((p - a).dot((b - a).cross(c - a)) > 0) return false;
  }
  return true;
}

TEST(MeshDistance, MatchesBruteForceAndConvexSign) {
  const io::TriangleMesh m = icosphere(0.5, 2);  // 320 faces
  MeshDistance md(m);
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  double max_err = 0.0;
  int inside = 0;
  for (int i = 0; i < 4000; ++i) {
    // Half the points near the surface (radius 0.5 +- 0.05), half anywhere in [-1, 1]^3.
    Eigen::Vector3d p(u(rng), u(rng), u(rng));
    if (i % 2) p = p.normalized() * (0.5 + 0.05 * u(rng));
    const MeshDistance::Closest c = md.closest(p);
    const double bf = brute_distance(m, p);
    max_err = std::max(max_err, std::abs(c.distance - bf));
    EXPECT_NEAR((p - c.point).norm(), c.distance, 1e-14);
    ASSERT_GE(c.face, 0);
    EXPECT_NEAR(brute_triangle(p, m.vertices.row(m.faces(c.face, 0)), m.vertices.row(m.faces(c.face, 1)),
                               m.vertices.row(m.faces(c.face, 2))),
                bf, 1e-12);
    if (bf < 1e-9) continue;
    const bool in = convex_inside(m, p);
    inside += in;
    EXPECT_EQ(c.signed_distance < 0, in) << "point " << p.transpose();
    EXPECT_DOUBLE_EQ(std::abs(c.signed_distance), c.distance);
  }
  std::printf("icosphere 320 faces: max |bvh - brute force| = %.2e over 4000 points, %d inside\n", max_err, inside);
  EXPECT_LT(max_err, 1e-12);
  EXPECT_GT(inside, 500);
}

TEST(MeshDistance, SignNearVerticesAndEdges) {
  // Points just off vertices and edge midpoints (where the face sign test alone is ambiguous).
  const io::TriangleMesh m = icosphere(1.0, 1);
  MeshDistance md(m);
  for (Eigen::Index v = 0; v < m.vertices.rows(); ++v) {
    const Eigen::Vector3d p = m.vertices.row(v);
    EXPECT_GT(md.signed_distance(1.001 * p), 0.0);
    EXPECT_LT(md.signed_distance(0.999 * p), 0.0);
    // Sideways offsets (tangential) plus a small radial part.
    const Eigen::Vector3d t = p.unitOrthogonal();
    EXPECT_GT(md.signed_distance(p + 0.01 * t + 0.002 * p), 0.0);
    EXPECT_LT(md.signed_distance(p + 0.01 * t - 0.02 * p), 0.0);
  }
  for (Eigen::Index f = 0; f < m.faces.rows(); ++f)
    for (int e = 0; e < 3; ++e) {
      const Eigen::Vector3d mid = 0.5 * (m.vertices.row(m.faces(f, e)) + m.vertices.row(m.faces(f, (e + 1) % 3)));
      EXPECT_GT(md.signed_distance(1.001 * mid), 0.0);
      EXPECT_LT(md.signed_distance(0.999 * mid), 0.0);
      EXPECT_NEAR(md.signed_distance(3.0 * mid), 2.0 * mid.norm(), 1e-12);  // nearest point is the edge
    }
}

struct TestTorus : SdfNode<TestTorus> {
  template <class T>
  T f(const Vec3<T>& p, int) const {
    return norm2(T(norm2(p(0), p(1)) - cst<T>(0.3)), p(2)) - cst<T>(0.1);
  }
  std::string type() const override { return "test_torus"; }
  Exactness exactness() const override { return Exactness::kExact; }
  toml::table to_toml() const override { return {}; }
};

TEST(MeshDistance, NonConvexTorusSignMatchesAnalytic) {
  // Marching-cubes torus: sign against the analytic torus where the surface is more than 2 cells away.
  const TestTorus torus;
  const double h = 0.9 / 48;
  const io::TriangleMesh m = mesh_sdf(torus, Eigen::Vector3d(-0.45, -0.45, -0.15), Eigen::Vector3d(0.45, 0.45, 0.15), 48);
  MeshDistance md(m);
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-0.5, 0.5);
  Points p(20000, 3);
  for (Eigen::Index i = 0; i < p.rows(); ++i) p.row(i) << u(rng), u(rng), 0.4 * u(rng);
  Eigen::VectorXd d, exact;
  md.signed_distances(p, d);
  torus.values(p, exact);
  int checked = 0, wrong = 0;
  double max_err = 0.0;
  for (Eigen::Index i = 0; i < p.rows(); ++i) {
    EXPECT_DOUBLE_EQ(d(i), md.signed_distance(p.row(i).transpose()));
    max_err = std::max(max_err, std::abs(d(i) - exact(i)));
    if (std::abs(exact(i)) < 2 * h) continue;
    ++checked;
    wrong += (d(i) < 0) != (exact(i) < 0);
  }
  std::printf("MC torus (h = %.4f, %ld faces): %d sign checks, %d wrong, max |d - exact| = %.2e\n", h,
              static_cast<long>(m.faces.rows()), checked, wrong, max_err);
  EXPECT_EQ(wrong, 0);
  EXPECT_LT(max_err, 0.1 * h);
}

struct TestBox : SdfNode<TestBox> {
  template <class T>
  T f(const Vec3<T>& p, int) const {
    Vec3<T> d;
    for (int k = 0; k < 3; ++k) d(k) = sabs(p(k)) - cst<T>(0.25);
    T outside = norm3(smax(d(0), cst<T>(0.0)), smax(d(1), cst<T>(0.0)), smax(d(2), cst<T>(0.0)));
    return outside + smin(smax(d(0), smax(d(1), d(2))), cst<T>(0.0));
  }
  std::string type() const override { return "test_box"; }
  Exactness exactness() const override { return Exactness::kExact; }
  toml::table to_toml() const override { return {}; }
};

TEST(MeshDistance, SignOnDegenerateMarchingCubesMesh) {
  // Box faces through grid nodes: marching cubes makes slivers (vertices 1e-6 cells from nodes).
  const double h = 1.0 / 32;
  const io::TriangleMesh m = mesh_sdf(TestBox{}, Eigen::Vector3d::Constant(-0.5), Eigen::Vector3d::Constant(0.5), 32);
  MeshDistance md(m);
  std::mt19937_64 rng(13);
  std::uniform_real_distribution<double> u(-0.5, 0.5);
  Points p(20000, 3);
  for (Eigen::Index i = 0; i < p.rows(); ++i) p.row(i) << u(rng), u(rng), u(rng);
  Eigen::VectorXd d, exact;
  md.signed_distances(p, d);
  TestBox{}.values(p, exact);
  int wrong = 0, checked = 0;
  for (Eigen::Index i = 0; i < p.rows(); ++i) {
    EXPECT_TRUE(std::isfinite(d(i)));
    if (std::abs(exact(i)) < 2 * h) continue;  // the one-cell chamfer at the box edges
    ++checked;
    wrong += (d(i) < 0) != (exact(i) < 0);
    EXPECT_NEAR(d(i), exact(i), 1.5 * h);
  }
  EXPECT_GT(checked, 10000);
  EXPECT_EQ(wrong, 0);
}

TEST(MeshDistance, RejectsOpenAndInconsistentMeshes) {
  const io::TriangleMesh closed = icosphere(1.0, 1);  // 80 faces, 120 edges
  io::TriangleMesh open = closed;
  open.faces.conservativeResize(closed.faces.rows() - 1, 3);  // one face missing: 3 boundary edges
  try {
    MeshDistance md(open);
    FAIL() << "open mesh accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("3 of 120 edges are not shared by exactly two faces"), std::string::npos)
        << e.what();
  }
  io::TriangleMesh flipped = closed;
  std::swap(flipped.faces(7, 0), flipped.faces(7, 1));
  try {
    MeshDistance md(flipped);
    FAIL() << "inconsistently oriented mesh accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("3 edges are traversed in the same direction"), std::string::npos) << e.what();
  }
  io::TriangleMesh doubled = closed;  // a face repeated: its edges are shared by 3 faces
  doubled.faces.conservativeResize(closed.faces.rows() + 1, 3);
  doubled.faces.row(closed.faces.rows()) = closed.faces.row(0);
  EXPECT_THROW(MeshDistance{doubled}, Error);
  io::TriangleMesh bad_index = closed;
  bad_index.faces(0, 0) = -1;
  EXPECT_THROW(MeshDistance{bad_index}, Error);
  EXPECT_THROW(MeshDistance{io::TriangleMesh{}}, Error);
  // A NaN query point is a numerical outcome: NaN distance, no face.
  const MeshDistance md(closed);
  const MeshDistance::Closest c = md.closest(Eigen::Vector3d(std::nan(""), 0.0, 0.0));
  EXPECT_EQ(c.face, -1);
  EXPECT_TRUE(std::isnan(c.signed_distance));
}

}  // namespace
}  // namespace surfsup::sdf
