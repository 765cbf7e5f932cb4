#include "sdf/mesh_distance.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <tuple>

#include "core/error.h"
#include "sdf/median_split.h"

namespace surfsup::sdf {
namespace {

constexpr int kLeafSize = 4;

// Feature of a triangle nearest to a point: the face, an edge (v_e, v_{e+1}) or a vertex v_e.
enum class Region { kFace, kEdge, kVertex };
struct Feature {
  Eigen::Vector3d point;
  Region region;
  int index;  // edge or vertex index 0..2 within the triangle
};

double box_dist2(const Eigen::Vector3d& p, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
  const Eigen::Vector3d d = (lo - p).cwiseMax(p - hi).cwiseMax(0.0);
  return d.squaredNorm();
}

// Closest point on segment v0 v1 (edge `e` of the triangle, from vertex e to vertex (e+1) % 3).
Feature closest_on_segment(const Eigen::Vector3d& p, const Eigen::Vector3d& v0, const Eigen::Vector3d& v1, int e) {
  const Eigen::Vector3d d = v1 - v0;
  const double len2 = d.squaredNorm();
  const double t = len2 > 0.0 ? (p - v0).dot(d) / len2 : 0.0;
  if (t <= 0.0) return {v0, Region::kVertex, e};
  if (t >= 1.0) return {v1, Region::kVertex, (e + 1) % 3};
  return {v0 + t * d, Region::kEdge, e};
}

// Ericson, Real-Time Collision Detection, 5.1.5, with the Voronoi region reported.
Feature closest_on_triangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                            const Eigen::Vector3d& c) {
  const Eigen::Vector3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0.0 && d2 <= 0.0) return {a, Region::kVertex, 0};
  const Eigen::Vector3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0.0 && d4 <= d3) return {b, Region::kVertex, 1};
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0) return {a + d1 / (d1 - d3) * ab, Region::kEdge, 0};
  const Eigen::Vector3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0.0 && d5 <= d6) return {c, Region::kVertex, 2};
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0) return {a + d2 / (d2 - d6) * ac, Region::kEdge, 2};
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0)
    return {b + (d4 - d3) / ((d4 - d3) + (d5 - d6)) * (c - b), Region::kEdge, 1};
  const double denom = 1.0 / (va + vb + vc);
  return {a + ab * (vb * denom) + ac * (vc * denom), Region::kFace, 0};
}

Feature closest_on_degenerate(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                              const Eigen::Vector3d& c) {
  const Eigen::Vector3d* v[3] = {&a, &b, &c};
  Feature best = closest_on_segment(p, a, b, 0);
  double best_d2 = (p - best.point).squaredNorm();
  for (int e = 1; e < 3; ++e) {
    Feature f = closest_on_segment(p, *v[e], *v[(e + 1) % 3], e);
    const double d2 = (p - f.point).squaredNorm();
    if (d2 < best_d2) {
      best = f;
      best_d2 = d2;
    }
  }
  return best;
}

}  // namespace

MeshDistance::MeshDistance(io::TriangleMesh mesh, bool require_closed) : mesh_(std::move(mesh)) {
  const Eigen::Index V = mesh_.vertices.rows(), F = mesh_.faces.rows();
  if (F == 0) fail("MeshDistance: the mesh has no faces");
  if (!mesh_.vertices.allFinite()) fail("MeshDistance: the mesh has non-finite vertex coordinates");
  if (mesh_.faces.minCoeff() < 0 || mesh_.faces.maxCoeff() >= V)
    fail("MeshDistance: face indices must lie in [0, {}), got [{}, {}]", V, mesh_.faces.minCoeff(),
         mesh_.faces.maxCoeff());
  for (Eigen::Index f = 0; f < F; ++f) {
    const int a = mesh_.faces(f, 0), b = mesh_.faces(f, 1), c = mesh_.faces(f, 2);
    if (a == b || b == c || c == a) fail("MeshDistance: face {} repeats a vertex ({}, {}, {})", f, a, b, c);
  }

  // Edges: (min, max, face, local edge), sorted; each undirected edge must occur exactly twice,
  // once in each direction.
  std::vector<std::tuple<int, int, int, int>> edges;
  edges.reserve(static_cast<std::size_t>(3 * F));
  for (Eigen::Index f = 0; f < F; ++f)
    for (int e = 0; e < 3; ++e) {
      const int u = mesh_.faces(f, e), v = mesh_.faces(f, (e + 1) % 3);
      edges.emplace_back(std::min(u, v), std::max(u, v), static_cast<int>(f), e);
    }
  std::sort(edges.begin(), edges.end());

  face_normal_.resize(F, 3);
  std::vector<bool> degenerate(static_cast<std::size_t>(F));
  for (Eigen::Index f = 0; f < F; ++f) {
    const Eigen::Vector3d a = mesh_.vertices.row(mesh_.faces(f, 0)), b = mesh_.vertices.row(mesh_.faces(f, 1)),
                          c = mesh_.vertices.row(mesh_.faces(f, 2));
    const Eigen::Vector3d n = (b - a).cross(c - a);
    const double scale = std::max({(b - a).squaredNorm(), (c - a).squaredNorm(), (c - b).squaredNorm()});
    // |n| = |ab| |ac| sin(angle): degenerate when the triangle's sine is below ~1e-12.
    const bool deg = !(n.norm() > 1e-12 * scale);
    degenerate[static_cast<std::size_t>(f)] = deg;
    face_normal_.row(f) = deg ? Eigen::RowVector3d::Zero() : Eigen::RowVector3d(n.normalized().transpose());
  }

  edge_normal_.resize(3 * F, 3);
  long bad_count = 0, bad_orientation = 0, num_edges = 0;
  for (std::size_t i = 0; i < edges.size();) {
    std::size_t j = i;
    while (j < edges.size() && std::get<0>(edges[j]) == std::get<0>(edges[i]) &&
           std::get<1>(edges[j]) == std::get<1>(edges[i]))
      ++j;
    ++num_edges;
    if (j - i != 2) {
      ++bad_count;
      Eigen::RowVector3d n = Eigen::RowVector3d::Zero();  // only used by open meshes, whose sign is not used
      for (std::size_t k = i; k < j; ++k) n += face_normal_.row(std::get<2>(edges[k]));
      for (std::size_t k = i; k < j; ++k) edge_normal_.row(3 * std::get<2>(edges[k]) + std::get<3>(edges[k])) = n;
    } else {
      const auto [u0, v0, f0, e0] = edges[i];
      const auto [u1, v1, f1, e1] = edges[i + 1];
      (void)u0, (void)v0, (void)u1, (void)v1;
      if (mesh_.faces(f0, e0) == mesh_.faces(f1, e1)) ++bad_orientation;  // same start vertex: same direction
      const Eigen::RowVector3d n = face_normal_.row(f0) + face_normal_.row(f1);
      edge_normal_.row(3 * f0 + e0) = n;
      edge_normal_.row(3 * f1 + e1) = n;
    }
    i = j;
  }
  closed_ = bad_count == 0 && bad_orientation == 0;
  if (!closed_ && require_closed)
    fail("MeshDistance: the mesh is not closed and consistently oriented: {} of {} edges are not shared by "
         "exactly two faces, {} edges are traversed in the same direction by both faces",
         bad_count, num_edges, bad_orientation);

  vertex_normal_ = Points::Zero(V, 3);
  for (Eigen::Index f = 0; f < F; ++f) {
    for (int k = 0; k < 3; ++k) {
      const int vi = mesh_.faces(f, k);
      const Eigen::Vector3d p = mesh_.vertices.row(vi);
      const Eigen::Vector3d u = Eigen::Vector3d(mesh_.vertices.row(mesh_.faces(f, (k + 1) % 3))) - p;
      const Eigen::Vector3d w = Eigen::Vector3d(mesh_.vertices.row(mesh_.faces(f, (k + 2) % 3))) - p;
      const double angle = std::atan2(u.cross(w).norm(), u.dot(w));
      vertex_normal_.row(vi) += angle * face_normal_.row(f);
    }
  }

  // Tree.
  std::vector<int> order(static_cast<std::size_t>(F));
  std::vector<Eigen::Vector3d> centroids(static_cast<std::size_t>(F));
  for (Eigen::Index f = 0; f < F; ++f) {
    order[static_cast<std::size_t>(f)] = static_cast<int>(f);
    centroids[static_cast<std::size_t>(f)] = (mesh_.vertices.row(mesh_.faces(f, 0)) + mesh_.vertices.row(mesh_.faces(f, 1)) +
                                              mesh_.vertices.row(mesh_.faces(f, 2))).transpose() / 3.0;
  }
  nodes_.reserve(static_cast<std::size_t>(2 * F / kLeafSize + 2));
  build(order, centroids, 0, static_cast<int>(F));
  tris_.resize(static_cast<std::size_t>(F));
  for (std::size_t i = 0; i < order.size(); ++i) {
    const int f = order[i];
    tris_[i] = {mesh_.vertices.row(mesh_.faces(f, 0)).transpose(), mesh_.vertices.row(mesh_.faces(f, 1)).transpose(),
                mesh_.vertices.row(mesh_.faces(f, 2)).transpose(), f, degenerate[static_cast<std::size_t>(f)]};
  }
}

int MeshDistance::build(std::vector<int>& order, std::vector<Eigen::Vector3d>& centroids, int first, int count) {
  const int id = static_cast<int>(nodes_.size());
  nodes_.emplace_back();
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
  for (int i = first; i < first + count; ++i) {
    const int f = order[static_cast<std::size_t>(i)];
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector3d v = mesh_.vertices.row(mesh_.faces(f, k));
      lo = lo.cwiseMin(v);
      hi = hi.cwiseMax(v);
    }
  }
  nodes_[static_cast<std::size_t>(id)].lo = lo;
  nodes_[static_cast<std::size_t>(id)].hi = hi;
  if (count <= kLeafSize) {
    nodes_[static_cast<std::size_t>(id)].first = first;
    nodes_[static_cast<std::size_t>(id)].count = count;
    return id;
  }
  const int half = median_split(order, centroids, first, count);
  const int left = build(order, centroids, first, half);
  const int right = build(order, centroids, first + half, count - half);
  nodes_[static_cast<std::size_t>(id)].left = left;
  nodes_[static_cast<std::size_t>(id)].right = right;
  return id;
}

MeshDistance::Closest MeshDistance::closest(const Eigen::Vector3d& p) const {
  if (!p.allFinite()) {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    return {Eigen::Vector3d::Constant(nan), -1, nan, nan};
  }
  double best = std::numeric_limits<double>::infinity();
  Feature best_feature{Eigen::Vector3d::Zero(), Region::kFace, 0};
  int best_tri = -1;
  struct Entry {
    int node;
    double d2;
  };
  Entry stack[128];
  int top = 0;
  stack[top++] = {0, box_dist2(p, nodes_[0].lo, nodes_[0].hi)};
  while (top > 0) {
    const Entry e = stack[--top];
    if (e.d2 >= best) continue;
    const Node& n = nodes_[static_cast<std::size_t>(e.node)];
    if (n.count > 0) {
      for (int i = n.first; i < n.first + n.count; ++i) {
        const Tri& t = tris_[static_cast<std::size_t>(i)];
        const Feature f = t.degenerate ? closest_on_degenerate(p, t.a, t.b, t.c) : closest_on_triangle(p, t.a, t.b, t.c);
        const double d2 = (p - f.point).squaredNorm();
        if (d2 < best) {
          best = d2;
          best_feature = f;
          best_tri = i;
        }
      }
      continue;
    }
    const Node& l = nodes_[static_cast<std::size_t>(n.left)];
    const Node& r = nodes_[static_cast<std::size_t>(n.right)];
    Entry el{n.left, box_dist2(p, l.lo, l.hi)}, er{n.right, box_dist2(p, r.lo, r.hi)};
    if (el.d2 > er.d2) std::swap(el, er);  // el nearer: pushed last, popped first
    if (er.d2 < best) stack[top++] = er;
    if (el.d2 < best) stack[top++] = el;
  }
  const Tri& t = tris_[static_cast<std::size_t>(best_tri)];
  Eigen::Vector3d normal;
  switch (best_feature.region) {
    case Region::kFace:
      normal = face_normal_.row(t.face).transpose();
      break;
    case Region::kEdge:
      normal = edge_normal_.row(3 * t.face + best_feature.index).transpose();
      break;
    default:
      normal = vertex_normal_.row(mesh_.faces(t.face, best_feature.index)).transpose();
      break;
  }
  Closest c;
  c.point = best_feature.point;
  c.face = t.face;
  c.distance = std::sqrt(best);
  c.signed_distance = closed_ && (p - c.point).dot(normal) < 0.0 ? -c.distance : c.distance;
  return c;
}

void MeshDistance::signed_distances(const Points& p, Eigen::VectorXd& out) const {
  const Eigen::Index n = p.rows();
  out.resize(n);
#pragma omp parallel for schedule(dynamic, 256) if (n > 256)
  for (Eigen::Index i = 0; i < n; ++i) out(i) = signed_distance(p.row(i).transpose());
}

}  // namespace surfsup::sdf
