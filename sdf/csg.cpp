#include "sdf/csg.h"

#include "core/error.h"
#include "sdf/primitive.h"

namespace surfsup::sdf {

const char* to_string(CsgOp op) {
  switch (op) {
    case CsgOp::kUnion: return "union";
    case CsgOp::kIntersection: return "intersection";
    case CsgOp::kDifference: return "difference";
  }
  return "?";
}

Csg::Csg(CsgOp op, std::vector<SdfPtr> children) : op_(op), smooth_(false) {
  children_ = std::move(children);
  if (children_.size() < 2) fail("{}: needs at least 2 children, got {}", type(), children_.size());
  for (const auto& c : children_)
    if (!c) fail("{}: null child", type());
}

Csg::Csg(CsgOp op, std::vector<SdfPtr> children, double k) : Csg(op, std::move(children)) {
  smooth_ = true;
  add_param("k", k, kMinLength, kMaxLength);
  check_own({k});
}

std::string Csg::type() const { return (smooth_ ? std::string("smooth_") : std::string()) + to_string(op_); }

toml::table Csg::to_toml() const {
  toml::table t;
  t.insert("type", type());
  if (!name().empty()) t.insert("name", name());
  if (smooth_) t.insert("k", params_[0].value);
  toml::array kids;
  for (const auto& c : children_) kids.push_back(c->to_toml());
  t.insert("children", std::move(kids));
  return t;
}

Aabb Csg::bounds() const {
  Aabb b = children_[0]->bounds();
  for (std::size_t c = 1; c < children_.size() && op_ != CsgOp::kDifference; ++c) {
    const Aabb o = children_[c]->bounds();
    if (op_ == CsgOp::kUnion) {
      b.lo = b.lo.cwiseMin(o.lo);
      b.hi = b.hi.cwiseMax(o.hi);
    } else {
      b.lo = b.lo.cwiseMax(o.lo);
      b.hi = b.hi.cwiseMin(o.hi);
    }
  }
  if (smooth_) {
    b.lo.array() -= params_[0].value;
    b.hi.array() += params_[0].value;
  }
  return b;
}

namespace {
// Polynomial smooth minimum with blend radius k.
template <class T>
T smooth_min(const T& a, const T& b, const T& k) {
  const T h = clamp(T(cst<T>(0.5) + cst<T>(0.5) * (b - a) / k), 0.0, 1.0);
  return b + h * (a - b) - k * h * (cst<T>(1.0) - h);
}
}  // namespace

template <class T>
T Csg::f(const Vec3<T>& p, int seed) const {
  // Values in the "min" domain: union takes min(F_i); intersection min(-F_i) = -max; difference
  // min(-F_0, F_1, ...) = -max(F_0, -F_1, ...).
  const double first_sign = op_ == CsgOp::kUnion ? 1.0 : -1.0;
  const double rest_sign = op_ == CsgOp::kIntersection ? -1.0 : 1.0;
  const double out_sign = op_ == CsgOp::kUnion ? 1.0 : -1.0;
  const T k = smooth_ ? param<T>(0, seed) : cst<T>(0.0);
  T acc = children_[0]->eval(p, child_seed(0, seed));
  if (first_sign < 0) acc = -acc;
  for (std::size_t c = 1; c < children_.size(); ++c) {
    T v = children_[c]->eval(p, child_seed(c, seed));
    if (rest_sign < 0) v = -v;
    acc = smooth_ ? smooth_min(acc, v, k) : smin(acc, v);
  }
  return out_sign < 0 ? T(-acc) : acc;
}
SURFSUP_SDF_INSTANTIATE(Csg);

}  // namespace surfsup::sdf
