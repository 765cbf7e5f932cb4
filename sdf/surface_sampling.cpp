#include "sdf/surface_sampling.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "core/error.h"

namespace surfsup::sdf {
namespace {

// Uniform in [0, 1) from the top 53 bits of one 64-bit draw.
double uniform01(std::mt19937_64& rng) { return static_cast<double>(rng() >> 11) * 0x1.0p-53; }

Eigen::Vector3d vertex(const io::TriangleMesh& m, Eigen::Index f, int c) {
  return m.vertices.row(m.faces(f, c)).transpose();
}

}  // namespace

SurfaceSamples sample_surface_with_normals(const io::TriangleMesh& m, int n, std::uint64_t seed) {
  if (n < 0) fail("sample_surface: point count {} must be non-negative", n);
  const Eigen::Index F = m.faces.rows(), V = m.vertices.rows();
  if (F > 0 && (m.faces.minCoeff() < 0 || m.faces.maxCoeff() >= V))
    fail("sample_surface: face indices must lie in [0, {}), got [{}, {}]", V, m.faces.minCoeff(), m.faces.maxCoeff());
  SurfaceSamples s;
  s.points.resize(n, 3);
  s.normals.resize(n, 3);
  s.faces.resize(n);
  if (n == 0) return s;

  // cdf[f] = total area of faces 0..f; normals of positive-area faces.
  std::vector<double> cdf(static_cast<std::size_t>(F));
  Points face_normal(F, 3);
  double total = 0.0;
  Eigen::Index last_positive = -1;
  for (Eigen::Index f = 0; f < F; ++f) {
    const Eigen::Vector3d c = (vertex(m, f, 1) - vertex(m, f, 0)).cross(vertex(m, f, 2) - vertex(m, f, 0));
    const double a = 0.5 * c.norm();
    if (!std::isfinite(a)) fail("sample_surface: face {} has non-finite vertices", f);
    if (a > 0.0) {
      last_positive = f;
      face_normal.row(f) = c.transpose() / c.norm();
    } else {
      face_normal.row(f).setZero();
    }
    total += a;
    cdf[static_cast<std::size_t>(f)] = total;
  }
  if (last_positive < 0) fail("sample_surface: the mesh has no face of positive area ({} faces)", F);

  std::mt19937_64 rng(seed);
  for (int i = 0; i < n; ++i) {
    const double target = uniform01(rng) * total;
    // First face whose cumulative area exceeds target: zero-area faces (equal cdf) are skipped.
    auto it = std::upper_bound(cdf.begin(), cdf.end(), target);
    Eigen::Index f = it == cdf.end() ? last_positive : static_cast<Eigen::Index>(it - cdf.begin());
    const double s1 = std::sqrt(uniform01(rng)), r2 = uniform01(rng);
    const Eigen::Vector3d p = (1.0 - s1) * vertex(m, f, 0) + s1 * (1.0 - r2) * vertex(m, f, 1) + s1 * r2 * vertex(m, f, 2);
    s.points.row(i) = p.transpose();
    s.normals.row(i) = face_normal.row(f);
    s.faces(i) = static_cast<int>(f);
  }
  return s;
}

Points sample_surface(const io::TriangleMesh& m, int n, std::uint64_t seed) {
  return sample_surface_with_normals(m, n, seed).points;
}

}  // namespace surfsup::sdf
