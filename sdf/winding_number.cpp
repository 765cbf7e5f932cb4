#include "sdf/winding_number.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Geometry>

#include "core/error.h"
#include "sdf/median_split.h"

namespace surfsup::sdf {

namespace {

constexpr int kLeafSize = 8;
const double kInv4Pi = 1.0 / (4.0 * M_PI);

// Signed solid angle of triangle (a, b, c) seen from the origin (a, b, c relative to the point):
// tan(Omega / 2) = a . (b x c) / (|a||b||c| + (a.b)|c| + (b.c)|a| + (c.a)|b|).
double solid_angle(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  const double la = a.norm(), lb = b.norm(), lc = c.norm();
  const double num = a.dot(b.cross(c));
  const double den = la * lb * lc + a.dot(b) * lc + b.dot(c) * la + c.dot(a) * lb;
  return 2.0 * std::atan2(num, den);
}

void check_faces(const io::TriangleMesh& mesh, const char* who) {
  const Eigen::Index F = mesh.faces.rows(), V = mesh.vertices.rows();
  if (F > 0 && (mesh.faces.minCoeff() < 0 || mesh.faces.maxCoeff() >= V))
    fail("{}: face indices must lie in [0, {})", who, V);
}

}  // namespace

void winding_numbers(const io::TriangleMesh& mesh, const Points& p, Eigen::VectorXd& w) {
  check_faces(mesh, "winding_numbers");
  const Eigen::Index F = mesh.faces.rows(), n = p.rows();
  w.resize(n);
#pragma omp parallel for schedule(dynamic, 64) if (n > 64)
  for (Eigen::Index i = 0; i < n; ++i) {
    const Eigen::Vector3d x = p.row(i).transpose();
    double sum = 0.0;
    for (Eigen::Index f = 0; f < F; ++f)
      sum += solid_angle(mesh.vertices.row(mesh.faces(f, 0)).transpose() - x,
                         mesh.vertices.row(mesh.faces(f, 1)).transpose() - x,
                         mesh.vertices.row(mesh.faces(f, 2)).transpose() - x);
    w[i] = sum * kInv4Pi;
  }
}

WindingNumberTree::WindingNumberTree(const io::TriangleMesh& mesh, double beta) : beta_(beta) {
  check_faces(mesh, "WindingNumberTree");
  if (!(beta > 1.0)) fail("WindingNumberTree: beta = {}: must be > 1", beta);
  const Eigen::Index F = mesh.faces.rows();
  if (F == 0) return;
  tris_.resize(static_cast<std::size_t>(F));
  std::vector<Eigen::Vector3d> centroids(static_cast<std::size_t>(F));
  std::vector<int> order(static_cast<std::size_t>(F));
  for (Eigen::Index f = 0; f < F; ++f) {
    const auto i = static_cast<std::size_t>(f);
    tris_[i] = {mesh.vertices.row(mesh.faces(f, 0)).transpose(), mesh.vertices.row(mesh.faces(f, 1)).transpose(),
                mesh.vertices.row(mesh.faces(f, 2)).transpose()};
    centroids[i] = (tris_[i].a + tris_[i].b + tris_[i].c) / 3.0;
    order[i] = static_cast<int>(f);
  }
  nodes_.reserve(static_cast<std::size_t>(4 * F / kLeafSize + 2));
  build(order, centroids, 0, static_cast<int>(F));
  std::vector<Tri> sorted(tris_.size());
  for (std::size_t i = 0; i < order.size(); ++i) sorted[i] = tris_[static_cast<std::size_t>(order[i])];
  tris_ = std::move(sorted);
}

// tris_ is still in face order here; order[first, first + count) are this node's faces.
int WindingNumberTree::build(std::vector<int>& order, const std::vector<Eigen::Vector3d>& centroids, int first, int count) {
  const int id = static_cast<int>(nodes_.size());
  nodes_.emplace_back();
  Node node;
  double area = 0.0;
  Eigen::Vector3d weighted = Eigen::Vector3d::Zero(), mean = Eigen::Vector3d::Zero();
  node.dipole.setZero();
  for (int i = first; i < first + count; ++i) {
    const auto f = static_cast<std::size_t>(order[static_cast<std::size_t>(i)]);
    const Tri& t = tris_[f];
    const Eigen::Vector3d an = 0.5 * (t.b - t.a).cross(t.c - t.a);
    const double a = an.norm();
    area += a;
    weighted += a * centroids[f];
    mean += centroids[f];
    node.dipole += an;
  }
  node.center = area > 0.0 ? Eigen::Vector3d(weighted / area) : Eigen::Vector3d(mean / count);
  node.moment.setZero();
  for (Eigen::Matrix3d& m : node.second) m.setZero();
  for (int i = first; i < first + count; ++i) {
    const auto f = static_cast<std::size_t>(order[static_cast<std::size_t>(i)]);
    const Tri& t = tris_[f];
    const Eigen::Vector3d an = 0.5 * (t.b - t.a).cross(t.c - t.a);
    node.moment += (centroids[f] - node.center) * an.transpose();
    // int_t y y^T dA = (A / 12) (sum_i y_i y_i^T + s s^T), y_i = v_i - c, s = sum_i y_i; times n_j.
    const Eigen::Vector3d y0 = t.a - node.center, y1 = t.b - node.center, y2 = t.c - node.center, s = y0 + y1 + y2;
    const Eigen::Matrix3d q = (y0 * y0.transpose() + y1 * y1.transpose() + y2 * y2.transpose() + s * s.transpose()) / 12.0;
    for (int j = 0; j < 3; ++j) node.second[j] += an[j] * q;
    for (const Eigen::Vector3d* v : {&t.a, &t.b, &t.c}) node.radius = std::max(node.radius, (*v - node.center).norm());
  }
  if (count <= kLeafSize) {
    node.first = first;
    node.count = count;
    nodes_[static_cast<std::size_t>(id)] = node;
    return id;
  }
  const int half = median_split(order, centroids, first, count);
  node.left = build(order, centroids, first, half);
  node.right = build(order, centroids, first + half, count - half);
  nodes_[static_cast<std::size_t>(id)] = node;
  return id;
}

double WindingNumberTree::operator()(const Eigen::Vector3d& p) const {
  if (nodes_.empty()) return 0.0;
  double sum = 0.0;  // of solid angles (exact leaves) and 4 pi x expansions
  int stack[128];
  int top = 0;
  stack[top++] = 0;
  while (top > 0) {
    const Node& n = nodes_[static_cast<std::size_t>(stack[--top])];
    const Eigen::Vector3d d = n.center - p;
    const double dist = d.norm();
    if (dist > beta_ * n.radius) {
      const double inv3 = 1.0 / (dist * dist * dist), inv5 = inv3 / (dist * dist);
      const double inv7 = inv5 / (dist * dist);
      double sd = 0.0, trd = 0.0, dsd = 0.0;
      for (int j = 0; j < 3; ++j) {
        const Eigen::Vector3d s = n.second[j] * d;
        sd += s[j];
        trd += n.second[j].trace() * d[j];
        dsd += d[j] * d.dot(s);
      }
      sum += n.dipole.dot(d) * inv3 + n.moment.trace() * inv3 - 3.0 * d.dot(n.moment * d) * inv5 +
             0.5 * (-3.0 * (2.0 * sd + trd) * inv5 + 15.0 * dsd * inv7);
    } else if (n.count > 0) {
      for (int i = n.first; i < n.first + n.count; ++i) {
        const Tri& t = tris_[static_cast<std::size_t>(i)];
        sum += solid_angle(t.a - p, t.b - p, t.c - p);
      }
    } else {
      stack[top++] = n.left;
      stack[top++] = n.right;
    }
  }
  return sum * kInv4Pi;
}

void WindingNumberTree::evaluate(const Points& p, Eigen::VectorXd& w) const {
  const Eigen::Index n = p.rows();
  w.resize(n);
#pragma omp parallel for schedule(dynamic, 64) if (n > 64)
  for (Eigen::Index i = 0; i < n; ++i) w[i] = (*this)(p.row(i).transpose());
}

}  // namespace surfsup::sdf
