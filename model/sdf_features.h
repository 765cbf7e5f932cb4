#pragma once
// The SDF features a SURFSUP model reads at its particles, F(x) and a gradient g(x), and their VJP
// (FeatureConfig::sdf_gradient_stencil, model/features.h).
//
//   stencil h = 0:  g = grad F(x), exact (the models trained before the thirty-second session).
//   stencil h > 0:  g_d = (F(x + h e_d) - F(x - h e_d)) / (2 h), the central difference of F.
//
// Why a stencil: the gradient of an exact SDF is discontinuous on the solid's medial set, which
// runs outside a solid wherever two parts of its surface are equally near (the axis of every hole,
// the bisector of every concave corner); its derivative there grows like 1 / (distance to the
// medial set). A learned step that reads grad F inherits both, so a particle near the axis of a
// funnel's hole has a step that jumps and an adjoint that is not the slope of the rollout (the
// thirty-first session's bowl: 17169 against a central difference of -8.0). F itself is
// 1-Lipschitz everywhere, so g is continuous, |g| <= 1, and its derivative is bounded by 1 / h;
// where F is smooth within h, g = grad F + O(h^2 |grad^3 F|) (exact at a plane).
//
// Positions are N x 3 (metres). One sampler per concurrent caller (it holds its scratch).
#include <vector>

#include <Eigen/Core>

#include "model/radius_graph.h"
#include "sdf/sdf.h"

namespace surfsup::model {

class SdfFeatureSampler {
 public:
  // stencil: h (m), >= 0 and finite; throws Error otherwise.
  explicit SdfFeatureSampler(double stencil = 0.0);
  double stencil() const { return stencil_; }

  // F (N, overwritten) and g (N x 3, overwritten) at x.
  void sample(const sdf::Sdf& surface, const Positions& x, Eigen::VectorXd& F, Positions& g);

  // Adjoint of sample() at the same x. Given dL_dF (N) and dL_dg (N x 3), ADDS
  //   dL/dx into *dL_dx (N x 3, may be null) and dL/dtheta into *dL_dtheta (Sdf::vjp's contract for
  //   `which`, may be null).
  void vjp(const sdf::Sdf& surface, const Positions& x, const Eigen::VectorXd& dL_dF, const Positions& dL_dg,
           Positions* dL_dx, Eigen::VectorXd* dL_dtheta, const std::vector<int>& which = {});

  std::size_t workspace_bytes() const;

 private:
  // points_ = the 7 stencil points of each row of x, row 7 i + k: k = 0 x_i, 1 + 2 d x_i + h e_d,
  // 2 + 2 d x_i - h e_d.
  void fill_points(const Positions& x);

  double stencil_;
  Positions points_, zero_, dL_dpoints_;
  Eigen::VectorXd values_, dL_dvalues_;
};

}  // namespace surfsup::model
