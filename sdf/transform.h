#pragma once
// Transform: a rigid motion and uniform scale of a child SDF,
//   F(p) = s F_child( R(axis, angle)^T (p - t) / s ),
// which keeps an exact child exact. Parameters (own, named "transform.<x>"): translate_x,
// translate_y, translate_z (m), angle (rad, about the fixed unit `axis`), scale (> 0). The
// child's parameters keep their names (the transform is transparent in parameter paths).
#include "sdf/sdf.h"

namespace surfsup::sdf {

class Transform final : public SdfNode<Transform> {
 public:
  // `axis` need not be unit length but must not be zero (throws Error).
  Transform(SdfPtr child, const Eigen::Vector3d& translate, const Eigen::Vector3d& axis, double angle,
            double scale);

  std::string type() const override { return children_[0]->type(); }
  Exactness exactness() const override { return children_[0]->exactness(); }
  // The child's table with a `transform = { translate, rotate_axis_angle, scale }` key.
  toml::table to_toml() const override;
  Aabb bounds() const override;  // the child's box, transformed, re-boxed
  const Eigen::Vector3d& axis() const { return axis_; }  // unit

  template <class T>
  T f(const Vec3<T>& p, int seed) const;

  // Batched overrides: the points are mapped into the child's frame and handed to the child's own
  // batched methods (a neural child then runs its GEMMs, not a Jet per point). The same values as
  // the per-point path up to rounding. vjp takes this path for dL_dp and the child's parameters
  // (through the child's vjp); the transform's own parameters go by the per-point Jets.
  void values(const Points& p, Eigen::VectorXd& F) const override;
  void values_and_gradients(const Points& p, Eigen::VectorXd& F, Points& grad) const override;
  void hessian_times(const Points& p, const Points& u, Points& Hu) const override;
  void vjp(const Points& p, const Eigen::VectorXd& dL_dF, const Points& dL_dgrad, Points* dL_dp,
           Eigen::VectorXd* dL_dtheta, const std::vector<int>& which = {}) const override;

 protected:
  std::string child_prefix(std::size_t) const override { return ""; }
  std::string own_prefix() const override { return "transform."; }

 private:
  Eigen::Vector3d axis_given_;  // as constructed (written back to TOML, so a round trip is exact)
  Eigen::Vector3d axis_;        // unit
  // The child's points q = R^T (p - t) / s, row-wise; R, s at the current parameters.
  Points to_child(const Points& p, Eigen::Matrix3d& R, double& s) const;
};

}  // namespace surfsup::sdf
