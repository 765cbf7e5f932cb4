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

 protected:
  std::string child_prefix(std::size_t) const override { return ""; }
  std::string own_prefix() const override { return "transform."; }

 private:
  Eigen::Vector3d axis_given_;  // as constructed (written back to TOML, so a round trip is exact)
  Eigen::Vector3d axis_;        // unit
};

}  // namespace surfsup::sdf
