#include "sdf/signed_samples.h"

#include <cmath>
#include <random>
#include <vector>

#include <Eigen/Geometry>

#include "core/error.h"
#include "sdf/mesh_distance.h"
#include "sdf/winding_number.h"

namespace surfsup::sdf {

Points uniform_box(int n, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Points p(n, 3);
  for (int i = 0; i < n; ++i)
    for (int a = 0; a < 3; ++a) p(i, a) = lo[a] + (hi[a] - lo[a]) * u(rng);
  return p;
}

Points jitter(const Points& p, double sigma_a, double sigma_b, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> nd(0.0, 1.0);
  Points out = p;
  for (Eigen::Index i = 0; i < p.rows(); ++i) {
    const double s = i % 2 ? sigma_b : sigma_a;
    for (int a = 0; a < 3; ++a) out(i, a) += s * nd(rng);
  }
  return out;
}

namespace {

// thin_faces with the mesh's winding-number tree already built (which checked the face indices).
io::TriangleMesh thin_faces_of(const io::TriangleMesh& mesh, const WindingNumberTree& tree, double min_thickness) {
  const Eigen::Index nf = mesh.faces.rows();
  Points behind(nf, 3);
  std::vector<char> has_normal(static_cast<std::size_t>(nf), 0);
  for (Eigen::Index f = 0; f < nf; ++f) {
    const Eigen::Vector3d a = mesh.vertices.row(mesh.faces(f, 0)), b = mesh.vertices.row(mesh.faces(f, 1)),
                          c = mesh.vertices.row(mesh.faces(f, 2));
    const Eigen::Vector3d n = (b - a).cross(c - a);
    const double len = n.norm();
    has_normal[static_cast<std::size_t>(f)] = len > 0;
    behind.row(f) = ((a + b + c) / 3.0 - (len > 0 ? min_thickness / len : 0.0) * n).transpose();
  }
  Eigen::VectorXd w;
  tree.evaluate(behind, w);
  io::TriangleMesh thin;
  thin.vertices = mesh.vertices;
  std::vector<Eigen::Index> keep;
  for (Eigen::Index f = 0; f < nf; ++f)
    if (has_normal[static_cast<std::size_t>(f)] && !(std::abs(w[f]) > 0.5)) keep.push_back(f);
  thin.faces.resize(static_cast<Eigen::Index>(keep.size()), 3);
  for (std::size_t k = 0; k < keep.size(); ++k) thin.faces.row(static_cast<Eigen::Index>(k)) = mesh.faces.row(keep[k]);
  return thin;
}

}  // namespace

io::TriangleMesh thin_faces(const io::TriangleMesh& mesh, double min_thickness) {
  if (!(min_thickness > 0) || !std::isfinite(min_thickness))
    fail("thin_faces: min_thickness = {}: must be positive and finite (m)", min_thickness);
  return thin_faces_of(mesh, WindingNumberTree(mesh), min_thickness);  // the tree checks the face indices first
}

Eigen::VectorXd signed_distances(const MeshDistance& md, const Points& p, double min_thickness) {
  if (!(min_thickness >= 0) || !std::isfinite(min_thickness))
    fail("signed_distances: min_thickness = {}: must be >= 0 and finite (m)", min_thickness);
  Eigen::VectorXd d, w;
  md.signed_distances(p, d);
  const WindingNumberTree tree(md.mesh());
  tree.evaluate(p, w);
  for (Eigen::Index i = 0; i < d.size(); ++i) d[i] = std::abs(w[i]) > 0.5 ? -std::abs(d[i]) : std::abs(d[i]);
  if (min_thickness > 0) {
    io::TriangleMesh thin = thin_faces_of(md.mesh(), tree, min_thickness);
    if (thin.faces.rows() > 0) {
      Eigen::VectorXd u;
      MeshDistance(std::move(thin), false).signed_distances(p, u);  // open: the unsigned distance
      for (Eigen::Index i = 0; i < d.size(); ++i) d[i] = std::min(d[i], u[i] - 0.5 * min_thickness);
    }
  }
  return d;
}

}  // namespace surfsup::sdf
