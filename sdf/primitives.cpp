#include "sdf/primitives.h"

#include <cmath>

#include "core/error.h"
#include "sdf/shape_math.h"

namespace surfsup::sdf {

int ShapeSpec::num_params() const {
  int n = 0;
  for (const auto& k : keys) n += static_cast<int>(k.param_names.size());
  return n;
}

namespace {
KeySpec length(std::string key, std::string doc) { return {key, {key}, kMinLength, kMaxLength, std::move(doc)}; }
KeySpec vec3(std::string key, double lo, double hi, std::string doc) {
  return {key, {key + "_x", key + "_y", key + "_z"}, lo, hi, std::move(doc)};
}
}  // namespace

// ---- Sphere ----------------------------------------------------------------------------------
Sphere::Sphere(double radius) { init({radius}); }
Aabb Sphere::bounds() const { return Aabb::centred(Eigen::Vector3d::Constant(params_[0].value)); }
const ShapeSpec& Sphere::spec() {
  static const ShapeSpec s{"sphere", Exactness::kExact, {length("radius", "radius (m)")}};
  return s;
}
template <class T>
T Sphere::f(const Vec3<T>& p, int seed) const {
  return shape::sphere(p, param<T>(0, seed));
}
SURFSUP_SDF_INSTANTIATE(Sphere);

// ---- Box -------------------------------------------------------------------------------------
Box::Box(const Eigen::Vector3d& size) { init({size.x(), size.y(), size.z()}); }
Aabb Box::bounds() const {
  return Aabb::centred(0.5 * Eigen::Vector3d(params_[0].value, params_[1].value, params_[2].value));
}
const ShapeSpec& Box::spec() {
  static const ShapeSpec s{"box", Exactness::kExact, {vec3("size", kMinLength, kMaxLength, "full edge lengths [x, y, z] (m)")}};
  return s;
}
template <class T>
T Box::f(const Vec3<T>& p, int seed) const {
  const T half = cst<T>(0.5);
  Vec3<T> h(half * param<T>(0, seed), half * param<T>(1, seed), half * param<T>(2, seed));
  return shape::box(p, h);
}
SURFSUP_SDF_INSTANTIATE(Box);

// ---- Cylinder --------------------------------------------------------------------------------
Cylinder::Cylinder(double radius, double height) { init({radius, height}); }
Aabb Cylinder::bounds() const {
  const double r = params_[0].value;
  return Aabb::centred({r, r, 0.5 * params_[1].value});
}
const ShapeSpec& Cylinder::spec() {
  static const ShapeSpec s{"cylinder", Exactness::kExact,
                           {length("radius", "radius (m)"), length("height", "height along z (m)")}};
  return s;
}
template <class T>
T Cylinder::f(const Vec3<T>& p, int seed) const {
  return shape::cylinder(p, param<T>(0, seed), T(cst<T>(0.5) * param<T>(1, seed)));
}
SURFSUP_SDF_INSTANTIATE(Cylinder);

// ---- Cone ------------------------------------------------------------------------------------
Cone::Cone(double radius, double height) { init({radius, height}); }
Aabb Cone::bounds() const {
  const double r = params_[0].value;
  return Aabb::centred({r, r, 0.5 * params_[1].value});
}
const ShapeSpec& Cone::spec() {
  static const ShapeSpec s{"cone", Exactness::kExact,
                           {length("radius", "base radius at z = -height/2 (m)"),
                            length("height", "height along z, apex at +height/2 (m)")}};
  return s;
}
template <class T>
T Cone::f(const Vec3<T>& p, int seed) const {
  return shape::capped_cone(p, T(cst<T>(0.5) * param<T>(1, seed)), param<T>(0, seed), cst<T>(0.0));
}
SURFSUP_SDF_INSTANTIATE(Cone);

// ---- CappedCone ------------------------------------------------------------------------------
CappedCone::CappedCone(double height, double r_bottom, double r_top) { init({height, r_bottom, r_top}); }
Aabb CappedCone::bounds() const {
  const double r = std::max(params_[1].value, params_[2].value);
  return Aabb::centred({r, r, 0.5 * params_[0].value});
}
const ShapeSpec& CappedCone::spec() {
  static const ShapeSpec s{"capped_cone", Exactness::kExact,
                           {length("height", "height along z (m)"),
                            {"r_bottom", {"r_bottom"}, 0.0, kMaxLength, "radius at z = -height/2 (m)"},
                            {"r_top", {"r_top"}, 0.0, kMaxLength, "radius at z = +height/2 (m)"}}};
  return s;
}
void CappedCone::validate(const std::vector<double>& v) const {
  if (v[1] + v[2] < kMinLength) fail("capped_cone: r_bottom and r_top cannot both be zero");
}
template <class T>
T CappedCone::f(const Vec3<T>& p, int seed) const {
  return shape::capped_cone(p, T(cst<T>(0.5) * param<T>(0, seed)), param<T>(1, seed), param<T>(2, seed));
}
SURFSUP_SDF_INSTANTIATE(CappedCone);

// ---- Torus -----------------------------------------------------------------------------------
Torus::Torus(double major_radius, double minor_radius) { init({major_radius, minor_radius}); }
Aabb Torus::bounds() const {
  const double R = params_[0].value + params_[1].value;
  return Aabb::centred({R, R, params_[1].value});
}
const ShapeSpec& Torus::spec() {
  static const ShapeSpec s{"torus", Exactness::kExact,
                           {length("major_radius", "radius of the centre circle, in the xy plane (m)"),
                            length("minor_radius", "radius of the tube, < major_radius (m)")}};
  return s;
}
void Torus::validate(const std::vector<double>& v) const {
  if (!(v[1] < v[0])) fail("torus: minor_radius = {} must be smaller than major_radius = {}", v[1], v[0]);
}
template <class T>
T Torus::f(const Vec3<T>& p, int seed) const {
  return shape::torus(p, param<T>(0, seed), param<T>(1, seed));
}
SURFSUP_SDF_INSTANTIATE(Torus);

// ---- Plane -----------------------------------------------------------------------------------
Plane::Plane(const Eigen::Vector3d& normal, double offset) { init({normal.x(), normal.y(), normal.z(), offset}); }
const ShapeSpec& Plane::spec() {
  static const ShapeSpec s{"plane", Exactness::kExact,
                           {vec3("normal", -kMaxLength, kMaxLength, "outward normal [x, y, z] (any length > 0)"),
                            {"offset", {"offset"}, -kMaxLength, kMaxLength, "signed distance of the plane from the origin (m)"}}};
  return s;
}
void Plane::validate(const std::vector<double>& v) const {
  if (std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]) < 1e-12) fail("plane: normal must not be zero");
}
template <class T>
T Plane::f(const Vec3<T>& p, int seed) const {
  const T nx = param<T>(0, seed), ny = param<T>(1, seed), nz = param<T>(2, seed);
  return (nx * p(0) + ny * p(1) + nz * p(2)) / norm3(nx, ny, nz) - param<T>(3, seed);
}
SURFSUP_SDF_INSTANTIATE(Plane);

// ---- Funnel ----------------------------------------------------------------------------------
Funnel::Funnel(double R, double H, double r1, double r2) { init({R, H, r1, r2}); }
Aabb Funnel::bounds() const {
  const double R = params_[0].value;
  return Aabb::centred({R, R, 0.5 * params_[1].value});
}
const ShapeSpec& Funnel::spec() {
  static const ShapeSpec s{"funnel", Exactness::kExact,
                           {length("R", "outer radius of the cylinder (m)"), length("H", "height along z (m)"),
                            length("r1", "opening radius at the top, r2 < r1 < R (m)"),
                            {"r2", {"r2"}, 0.0, kMaxLength, "opening radius at the bottom, 0 <= r2 < r1 (m)"}}};
  return s;
}
void Funnel::validate(const std::vector<double>& v) const {
  if (!(v[2] < v[0])) fail("funnel: r1 = {} must be smaller than R = {}", v[2], v[0]);
  if (!(v[3] < v[2])) fail("funnel: r2 = {} must be smaller than r1 = {}", v[3], v[2]);
}
template <class T>
T Funnel::f(const Vec3<T>& p, int seed) const {
  const T R = param<T>(0, seed), H = param<T>(1, seed), r1 = param<T>(2, seed), r2 = param<T>(3, seed);
  const T hh = cst<T>(0.5) * H;
  // The meridian profile in (|p.xy|, z), counter-clockwise: bottom rim of the hole, outer bottom
  // edge, outer top edge, top rim of the hole. The nearest point of a solid of revolution lies in
  // the point's own meridian half-plane, so the profile's 2-D distance is the exact 3-D one.
  const std::array<Vec2<T>, 4> profile{Vec2<T>(r2, T(-hh)), Vec2<T>(R, T(-hh)), Vec2<T>(R, hh), Vec2<T>(r1, hh)};
  return shape::convex_polygon(norm2(p(0), p(1)), p(2), profile);
}
SURFSUP_SDF_INSTANTIATE(Funnel);

// ---- Bowl ------------------------------------------------------------------------------------
Bowl::Bowl(double radius, double cut, double thickness) { init({radius, cut, thickness}); }
Aabb Bowl::bounds() const {
  const double r = params_[0].value + params_[2].value;
  return {{-r, -r, -r}, {r, r, params_[1].value + params_[2].value}};
}
const ShapeSpec& Bowl::spec() {
  static const ShapeSpec s{"bowl", Exactness::kExact,
                           {length("radius", "radius of the shell's mid-surface (m)"),
                            {"cut", {"cut"}, -kMaxLength, kMaxLength, "height of the rim plane above the centre, |cut| < radius (m)"},
                            length("thickness", "half-thickness of the wall, < radius (m)")}};
  return s;
}
void Bowl::validate(const std::vector<double>& v) const {
  if (!(std::abs(v[1]) < v[0])) fail("bowl: |cut| = {} must be smaller than radius = {}", std::abs(v[1]), v[0]);
  if (!(v[2] < v[0])) fail("bowl: thickness = {} must be smaller than radius = {}", v[2], v[0]);
}
template <class T>
T Bowl::f(const Vec3<T>& p, int seed) const {
  return shape::cut_hollow_sphere(p, param<T>(0, seed), param<T>(1, seed), param<T>(2, seed));
}
SURFSUP_SDF_INSTANTIATE(Bowl);

// ---- Container -------------------------------------------------------------------------------
Container::Container(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
  init({lo.x(), lo.y(), lo.z(), hi.x(), hi.y(), hi.z()});
}
const ShapeSpec& Container::spec() {
  static const ShapeSpec s{"container", Exactness::kExact,
                           {vec3("min", -kMaxLength, kMaxLength, "lower corner of the box [x, y, z] (m)"),
                            vec3("max", -kMaxLength, kMaxLength, "upper corner of the box [x, y, z] (m)")}};
  return s;
}
void Container::validate(const std::vector<double>& v) const {
  static const char* axis[3] = {"x", "y", "z"};
  for (int k = 0; k < 3; ++k)
    if (!(v[3 + k] - v[k] >= kMinLength))
      fail("container: max_{} = {} must be larger than min_{} = {}", axis[k], v[3 + k], axis[k], v[k]);
}
Eigen::Vector3d Container::lo() const { return {params_[0].value, params_[1].value, params_[2].value}; }
Eigen::Vector3d Container::hi() const { return {params_[3].value, params_[4].value, params_[5].value}; }
template <class T>
T Container::f(const Vec3<T>& p, int seed) const {
  const T half = cst<T>(0.5);
  Vec3<T> q, h;
  for (int k = 0; k < 3; ++k) {
    const T lo = param<T>(k, seed), hi = param<T>(3 + k, seed);
    q(k) = p(k) - half * (lo + hi);
    h(k) = half * (hi - lo);
  }
  return -shape::box(q, h);
}
SURFSUP_SDF_INSTANTIATE(Container);

}  // namespace surfsup::sdf
