#include "sdf/winding_number.h"

#include <cmath>

#include <Eigen/Geometry>

#include "core/error.h"

namespace surfsup::sdf {

void winding_numbers(const io::TriangleMesh& mesh, const Points& p, Eigen::VectorXd& w) {
  const Eigen::Index F = mesh.faces.rows(), V = mesh.vertices.rows(), n = p.rows();
  if (F > 0 && (mesh.faces.minCoeff() < 0 || mesh.faces.maxCoeff() >= V))
    fail("winding_numbers: face indices must lie in [0, {})", V);
  w.resize(n);
  const double inv_4pi = 1.0 / (4.0 * M_PI);
#pragma omp parallel for schedule(dynamic, 64) if (n > 64)
  for (Eigen::Index i = 0; i < n; ++i) {
    const Eigen::Vector3d x = p.row(i).transpose();
    double sum = 0.0;
    for (Eigen::Index f = 0; f < F; ++f) {
      const Eigen::Vector3d a = mesh.vertices.row(mesh.faces(f, 0)).transpose() - x;
      const Eigen::Vector3d b = mesh.vertices.row(mesh.faces(f, 1)).transpose() - x;
      const Eigen::Vector3d c = mesh.vertices.row(mesh.faces(f, 2)).transpose() - x;
      const double la = a.norm(), lb = b.norm(), lc = c.norm();
      // tan(Omega / 2) = a . (b x c) / (|a||b||c| + (a.b)|c| + (b.c)|a| + (c.a)|b|)
      const double num = a.dot(b.cross(c));
      const double den = la * lb * lc + a.dot(b) * lc + b.dot(c) * la + c.dot(a) * lb;
      sum += 2.0 * std::atan2(num, den);
    }
    w[i] = sum * inv_4pi;
  }
}

}  // namespace surfsup::sdf
