#include "io/mesh_stats.h"

#include <algorithm>
#include <cstdint>
#include <vector>

#include <Eigen/Geometry>

namespace surfsup::io {

MeshStats mesh_stats(const TriangleMesh& mesh) {
  MeshStats s;
  s.vertices = static_cast<long>(mesh.vertices.rows());
  s.faces = static_cast<long>(mesh.faces.rows());
  // Directed edges as (min, max, direction) keys, sorted; each undirected edge is a run.
  struct Half {
    std::int64_t a, b;
    bool forward;
  };
  std::vector<Half> half;
  half.reserve(static_cast<std::size_t>(3 * s.faces));
  for (Eigen::Index f = 0; f < mesh.faces.rows(); ++f) {
    const Eigen::Vector3d p0 = mesh.vertices.row(mesh.faces(f, 0)).transpose();
    const Eigen::Vector3d p1 = mesh.vertices.row(mesh.faces(f, 1)).transpose();
    const Eigen::Vector3d p2 = mesh.vertices.row(mesh.faces(f, 2)).transpose();
    s.area += 0.5 * (p1 - p0).cross(p2 - p0).norm();
    s.volume += p0.dot(p1.cross(p2)) / 6.0;
    for (int k = 0; k < 3; ++k) {
      const std::int64_t u = mesh.faces(f, k), v = mesh.faces(f, (k + 1) % 3);
      half.push_back({std::min(u, v), std::max(u, v), u < v});
    }
  }
  std::sort(half.begin(), half.end(), [](const Half& x, const Half& y) {
    return x.a != y.a ? x.a < y.a : x.b != y.b ? x.b < y.b : x.forward < y.forward;
  });
  for (std::size_t i = 0; i < half.size();) {
    std::size_t j = i;
    int fwd = 0, bwd = 0;
    while (j < half.size() && half[j].a == half[i].a && half[j].b == half[i].b) (half[j++].forward ? fwd : bwd)++;
    ++s.edges;
    const int uses = fwd + bwd;
    if (uses == 1) ++s.boundary_edges;
    if (uses > 2) ++s.nonmanifold_edges;
    if (uses == 2 && fwd != 1) ++s.misoriented_edges;
    i = j;
  }
  return s;
}

}  // namespace surfsup::io
