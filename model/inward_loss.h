#pragma once
// The loss of one particle's normalised acceleration residual with an extra weight on its inward
// component near a surface (beyond the paper; TrainingSettings::inward_lambda, model/training.h).
//
//   r     residual a_pred - a* in normalised units (3)
//   w     the particle's weight (lambda, lid_lambda, ... : model/training.h)
//   u     unit vector in normalised units along the surface's outward normal n: u = (sigma . n) /
//         |sigma . n| with sigma the model's acc_std, so that r . u < 0 exactly when the physical
//         residual sigma . r points into the surface (e . n < 0); the zero vector: no surface term
//   extra inward_lambda - 1 (>= 0)
//
//   L = w ( |r|^2 + extra (r . u)^2 [r . u < 0] )
//
// The hinge is quadratic, so L is continuously differentiable. Adds c L to *loss and writes c dL/dr
// to *grad (overwritten) when grad is not null; c is the caller's scale (e.g. 1 / (3 N)). The
// |r|^2 part is added per dimension in order 0, 1, 2 as w r_d r_d c, so that with extra = 0 the
// sum equals the plain weighted loss of earlier versions bit for bit (trained models reproduce).
#include <Eigen/Core>

namespace surfsup::model {

inline void add_inward_weighted_loss(const Eigen::Vector3d& r, double w, const Eigen::Vector3d& u, double extra,
                                     double c, double* loss, Eigen::Vector3d* grad) {
  for (int d = 0; d < 3; ++d) *loss += w * r[d] * r[d] * c;
  if (grad) *grad = 2.0 * w * r * c;
  const double s = r.dot(u);
  if (extra > 0 && s < 0) {
    *loss += w * extra * s * s * c;
    if (grad) *grad += 2.0 * w * extra * s * c * u;
  }
}

// u of add_inward_weighted_loss from the surface gradient grad_F (m/m) and acc_std; zero where the
// gradient is (numerically) zero.
inline Eigen::Vector3d inward_direction(const Eigen::Vector3d& grad_F, const Eigen::Vector3d& acc_std) {
  const Eigen::Vector3d v = acc_std.cwiseProduct(grad_F);
  const double norm = v.norm();
  return norm > 1e-12 * acc_std.norm() ? Eigen::Vector3d(v / norm) : Eigen::Vector3d::Zero();
}

}  // namespace surfsup::model
