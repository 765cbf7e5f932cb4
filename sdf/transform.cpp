#include "sdf/transform.h"

#include <cmath>

#include <Eigen/Geometry>

#include "core/error.h"
#include "sdf/primitive.h"

namespace surfsup::sdf {

Transform::Transform(SdfPtr child, const Eigen::Vector3d& translate, const Eigen::Vector3d& axis, double angle,
                     double scale) {
  if (!child) fail("transform: null child");
  if (!(axis.norm() > 1e-12)) fail("transform: rotation axis must not be zero");
  axis_given_ = axis;
  axis_ = axis.normalized();
  children_.push_back(std::move(child));
  constexpr double kInf = std::numeric_limits<double>::infinity();
  add_param("translate_x", translate.x(), -kMaxLength, kMaxLength);
  add_param("translate_y", translate.y(), -kMaxLength, kMaxLength);
  add_param("translate_z", translate.z(), -kMaxLength, kMaxLength);
  add_param("angle", angle, -kInf, kInf);
  add_param("scale", scale, 1e-6, 1e6);
  check_own({translate.x(), translate.y(), translate.z(), angle, scale});
}

toml::table Transform::to_toml() const {
  toml::table t = children_[0]->to_toml();
  if (!name().empty()) t.insert_or_assign("name", name());
  toml::table tr;
  tr.insert("translate", toml::array{params_[0].value, params_[1].value, params_[2].value});
  tr.insert("rotate_axis_angle", toml::array{axis_given_.x(), axis_given_.y(), axis_given_.z(), params_[3].value});
  tr.insert("scale", params_[4].value);
  t.insert_or_assign("transform", std::move(tr));
  return t;
}

Aabb Transform::bounds() const {
  const Aabb c = children_[0]->bounds();
  if (!c.bounded()) return {};
  const Eigen::Matrix3d R = Eigen::AngleAxisd(params_[3].value, axis_).toRotationMatrix();
  const Eigen::Vector3d t(params_[0].value, params_[1].value, params_[2].value);
  const double s = params_[4].value;
  Aabb out{Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity()),
           Eigen::Vector3d::Constant(-std::numeric_limits<double>::infinity())};
  for (int corner = 0; corner < 8; ++corner) {
    Eigen::Vector3d x;
    for (int k = 0; k < 3; ++k) x(k) = (corner >> k & 1) ? c.hi(k) : c.lo(k);
    const Eigen::Vector3d y = R * (s * x) + t;
    out.lo = out.lo.cwiseMin(y);
    out.hi = out.hi.cwiseMax(y);
  }
  return out;
}

Points Transform::to_child(const Points& p, Eigen::Matrix3d& R, double& s) const {
  R = Eigen::AngleAxisd(params_[3].value, axis_).toRotationMatrix();
  s = params_[4].value;
  const Eigen::RowVector3d t(params_[0].value, params_[1].value, params_[2].value);
  return ((p.rowwise() - t) * R) / s;  // row form of R^T (p - t) / s
}

void Transform::values(const Points& p, Eigen::VectorXd& F) const {
  Eigen::Matrix3d R;
  double s = 1;
  children_[0]->values(to_child(p, R, s), F);
  F *= s;
}

void Transform::values_and_gradients(const Points& p, Eigen::VectorXd& F, Points& grad) const {
  Eigen::Matrix3d R;
  double s = 1;
  Points g;
  children_[0]->values_and_gradients(to_child(p, R, s), F, g);
  F *= s;
  grad = g * R.transpose();  // grad F = R grad_child
}

void Transform::hessian_times(const Points& p, const Points& u, Points& Hu) const {
  Eigen::Matrix3d R;
  double s = 1;
  const Points q = to_child(p, R, s);
  Points h;
  children_[0]->hessian_times(q, Points((u * R) / s), h);  // H u = R H_child R^T u / s
  Hu = h * R.transpose();
}

void Transform::vjp(const Points& p, const Eigen::VectorXd& dL_dF, const Points& dL_dgrad, Points* dL_dp,
                    Eigen::VectorXd* dL_dtheta, const std::vector<int>& which) const {
  if (dL_dtheta) {
    // The transform's own parameters by the per-point path (Jets); the child's through its own
    // batched vjp: F = s F_child(q) and grad F = R grad_child(q), with q independent of the
    // child's parameters, so they see dL_dF_child = s dL_dF and dL_dgrad_child = R^T dL_dgrad
    // (a neural or DeepSDF child then runs its batched reverse pass, not a Jet per point).
    const int own = static_cast<int>(params_.size()), total = num_params();
    std::vector<int> all;
    if (which.empty())
      for (int k = 0; k < total; ++k) all.push_back(k);
    const std::vector<int>& w = which.empty() ? all : which;
    if (dL_dtheta->size() != static_cast<Eigen::Index>(w.size()))
      fail("Transform::vjp: dL_dtheta has {} entries, expected {}", dL_dtheta->size(), w.size());
    std::vector<int> own_which, own_at, child_which, child_at;
    for (std::size_t k = 0; k < w.size(); ++k) {
      if (w[k] < 0 || w[k] >= total) fail("Transform::vjp: parameter index {} out of range ({} parameters)", w[k], total);
      if (w[k] < own) {
        own_which.push_back(w[k]);
        own_at.push_back(static_cast<int>(k));
      } else {
        child_which.push_back(w[k] - own);
        child_at.push_back(static_cast<int>(k));
      }
    }
    if (!own_which.empty()) {
      Eigen::VectorXd d = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(own_which.size()));
      Sdf::vjp(p, dL_dF, dL_dgrad, nullptr, &d, own_which);
      for (std::size_t k = 0; k < own_at.size(); ++k) (*dL_dtheta)[own_at[k]] += d[static_cast<Eigen::Index>(k)];
    }
    if (!child_which.empty()) {
      Eigen::Matrix3d R;
      double scale = 1;
      const Points q = to_child(p, R, scale);
      Eigen::VectorXd d = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(child_which.size()));
      children_[0]->vjp(q, Eigen::VectorXd(scale * dL_dF), Points(dL_dgrad * R), nullptr, &d, child_which);
      for (std::size_t k = 0; k < child_at.size(); ++k) (*dL_dtheta)[child_at[k]] += d[static_cast<Eigen::Index>(k)];
    }
  }
  if (!dL_dp) return;
  if (dL_dF.size() != p.rows() || dL_dgrad.rows() != p.rows() || dL_dp->rows() != p.rows())
    fail("Transform::vjp: {} points, {} dL_dF, {} dL_dgrad and {} dL_dp rows", p.rows(), dL_dF.size(), dL_dgrad.rows(),
         dL_dp->rows());
  Eigen::VectorXd F;
  Points g;
  values_and_gradients(p, F, g);
  dL_dp->array() += g.array().colwise() * dL_dF.array();
  if (is_zero(dL_dgrad)) return;
  Points Hv;
  hessian_times(p, dL_dgrad, Hv);
  *dL_dp += Hv;
}

template <class T>
T Transform::f(const Vec3<T>& p, int seed) const {
  using std::cos;
  using std::sin;
  const T angle = param<T>(3, seed), s = param<T>(4, seed);
  // d = p - t, then rotate by -angle (R^T d, Rodrigues) and divide by s.
  T d[3] = {p(0) - param<T>(0, seed), p(1) - param<T>(1, seed), p(2) - param<T>(2, seed)};
  const T c = cos(angle), sn = sin(angle);
  const T a[3] = {cst<T>(axis_.x()), cst<T>(axis_.y()), cst<T>(axis_.z())};
  const T a_dot_d = a[0] * d[0] + a[1] * d[1] + a[2] * d[2];
  const T cross[3] = {a[1] * d[2] - a[2] * d[1], a[2] * d[0] - a[0] * d[2], a[0] * d[1] - a[1] * d[0]};
  Vec3<T> q;
  for (int k = 0; k < 3; ++k) q(k) = (d[k] * c - cross[k] * sn + a[k] * a_dot_d * (cst<T>(1.0) - c)) / s;
  return s * children_[0]->eval(q, child_seed(0, seed));
}
SURFSUP_SDF_INSTANTIATE(Transform);

}  // namespace surfsup::sdf
