// Uniform surface sampling: points on the mesh, determinism, uniformity by area.
#include "sdf/surface_sampling.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>

#include "core/error.h"

namespace surfsup::sdf {
namespace {

// Axis-aligned box [0, sx] x [0, sy] x [0, sz], 12 outward-facing triangles; faces 2k, 2k + 1
// form box side k: -x, +x, -y, +y, -z, +z.
io::TriangleMesh box_mesh(double sx, double sy, double sz) {
  io::TriangleMesh m;
  m.vertices.resize(8, 3);
  for (int c = 0; c < 8; ++c) m.vertices.row(c) << (c & 1) * sx, ((c >> 1) & 1) * sy, ((c >> 2) & 1) * sz;
  m.faces.resize(12, 3);
  m.faces << 0, 4, 6, 0, 6, 2,  // -x
      1, 3, 7, 1, 7, 5,         // +x
      0, 1, 5, 0, 5, 4,         // -y
      2, 6, 7, 2, 7, 3,         // +y
      0, 2, 3, 0, 3, 1,         // -z
      4, 5, 7, 4, 7, 6;         // +z
  return m;
}

TEST(SurfaceSampling, PointsLieOnTheirTrianglesWithOutwardNormals) {
  const io::TriangleMesh m = box_mesh(1.0, 2.0, 3.0);
  const SurfaceSamples s = sample_surface_with_normals(m, 5000, 42);
  ASSERT_EQ(s.points.rows(), 5000);
  ASSERT_EQ(s.normals.rows(), 5000);
  ASSERT_EQ(s.faces.size(), 5000);
  const Eigen::Vector3d centre(0.5, 1.0, 1.5);
  for (int i = 0; i < 5000; ++i) {
    const int f = s.faces(i);
    const Eigen::Vector3d a = m.vertices.row(m.faces(f, 0)), b = m.vertices.row(m.faces(f, 1)),
                          c = m.vertices.row(m.faces(f, 2));
    const Eigen::Vector3d p = s.points.row(i).transpose();
    const Eigen::Vector3d n = (b - a).cross(c - a);
    // Barycentric coordinates of p in (a, b, c): all in [0, 1], and p in the plane.
    const double area2 = n.squaredNorm();
    const double u = (c - b).cross(p - b).dot(n) / area2, v = (a - c).cross(p - c).dot(n) / area2;
    const double w = 1.0 - u - v;
    EXPECT_NEAR((p - a).dot(n.normalized()), 0.0, 1e-12);
    EXPECT_GE(std::min({u, v, w}), -1e-12);
    EXPECT_LE(std::max({u, v, w}), 1.0 + 1e-12);
    EXPECT_NEAR((s.normals.row(i).transpose() - n.normalized()).norm(), 0.0, 1e-12);
    EXPECT_GT(s.normals.row(i).dot((p - centre).transpose()), 0.0);
  }
  EXPECT_TRUE(sample_surface(m, 5000, 42) == s.points);
}

TEST(SurfaceSampling, DeterministicForASeed) {
  const io::TriangleMesh m = box_mesh(1.0, 1.0, 1.0);
  const Points a = sample_surface(m, 1000, 7), b = sample_surface(m, 1000, 7), c = sample_surface(m, 1000, 8);
  EXPECT_TRUE(a == b);
  EXPECT_FALSE(a == c);
  // The first n points do not depend on how many are drawn after them.
  EXPECT_TRUE(sample_surface(m, 10, 7) == a.topRows(10));
  EXPECT_EQ(sample_surface(m, 0, 7).rows(), 0);
}

TEST(SurfaceSampling, UniformByArea) {
  const double sx = 1.0, sy = 2.0, sz = 3.0;
  const io::TriangleMesh m = box_mesh(sx, sy, sz);
  const int n = 200000;
  const SurfaceSamples s = sample_surface_with_normals(m, n, 1234);
  const double side_area[3] = {sy * sz, sx * sz, sx * sy};
  const double total = 2.0 * (side_area[0] + side_area[1] + side_area[2]);
  double worst_sigma = 0.0;
  for (int side = 0; side < 6; ++side) {
    // Points on side `side` (faces 2 side, 2 side + 1), and their centroid.
    int count = 0;
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (int i = 0; i < n; ++i)
      if (s.faces(i) / 2 == side) {
        ++count;
        mean += s.points.row(i).transpose();
      }
    const double p = side_area[side / 2] / total;
    const double sigma = std::sqrt(p * (1 - p) / n);
    const double z = std::abs(count / double(n) - p) / sigma;
    worst_sigma = std::max(worst_sigma, z);
    EXPECT_LT(z, 4.5) << "side " << side;
    // Within a side, uniform: the mean is the side's centre (std of a coordinate over a side of
    // length L is L / sqrt(12)).
    mean /= count;
    Eigen::Vector3d centre(sx / 2, sy / 2, sz / 2);
    centre(side / 2) = (side % 2) * Eigen::Vector3d(sx, sy, sz)(side / 2);
    const Eigen::Vector3d len(sx, sy, sz);
    for (int k = 0; k < 3; ++k)
      if (k != side / 2) {
        EXPECT_LT(std::abs(mean(k) - centre(k)), 4.5 * len(k) / std::sqrt(12.0 * count));
      }
  }
  std::printf("box sides: worst face-share deviation %.2f sigma\n", worst_sigma);
}

TEST(SurfaceSampling, UniformInsideATriangle) {
  io::TriangleMesh m;
  m.vertices.resize(3, 3);
  m.vertices << 0, 0, 0, 4, 0, 0, 0, 1, 0;
  m.faces.resize(1, 3);
  m.faces << 0, 1, 2;
  const int n = 100000;
  const Points p = sample_surface(m, n, 99);
  // The sub-triangle at vertex a with half the legs (x / 4 + y < 1/2) holds 1/4 of the area.
  int near_a = 0;
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  for (int i = 0; i < n; ++i) {
    if (p(i, 0) / 4.0 + p(i, 1) < 0.5) ++near_a;
    mean += p.row(i).head<2>().transpose();
  }
  mean /= n;
  const double q = 0.25, sigma = std::sqrt(q * (1 - q) / n);
  EXPECT_LT(std::abs(near_a / double(n) - q), 4.5 * sigma);
  EXPECT_NEAR(mean(0), 4.0 / 3.0, 0.02);
  EXPECT_NEAR(mean(1), 1.0 / 3.0, 0.005);
}

TEST(SurfaceSampling, SkipsZeroAreaFacesAndRejectsBadInput) {
  io::TriangleMesh m = box_mesh(1, 1, 1);
  // Append a zero-area face (collinear vertices) — it must never be picked.
  m.vertices.conservativeResize(10, 3);
  m.vertices.row(8) << 0.5, 0, 0;
  m.vertices.row(9) << 0.25, 0, 0;
  m.faces.conservativeResize(13, 3);
  m.faces.row(12) << 0, 8, 9;
  const SurfaceSamples s = sample_surface_with_normals(m, 20000, 3);
  EXPECT_LT(s.faces.maxCoeff(), 12);
  EXPECT_THROW(sample_surface(m, -1, 3), Error);
  io::TriangleMesh bad = m;
  bad.faces(0, 0) = 10;
  EXPECT_THROW(sample_surface(bad, 1, 3), Error);
  io::TriangleMesh flat;
  flat.vertices = m.vertices.topRows(10);
  flat.faces = m.faces.bottomRows(1);
  EXPECT_THROW(sample_surface(flat, 1, 3), Error);
  EXPECT_THROW(sample_surface(io::TriangleMesh{}, 1, 3), Error);
}

}  // namespace
}  // namespace surfsup::sdf
