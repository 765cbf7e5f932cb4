#pragma once
// Analytic primitives (DESIGN.md, sdf/). All are centred at the origin with their axis along z;
// place them with a Transform. Parameters (in this order) and exactness are in each spec();
// `docs/surfaces.md` lists them. Each f<T> is the closed form of sdf/shape_math.h.
#include "sdf/primitive.h"

namespace surfsup::sdf {

// Sphere of `radius`. Exact.
class Sphere final : public Primitive<Sphere> {
 public:
  explicit Sphere(double radius);
  explicit Sphere(const std::vector<double>& values) { init(values); }
  static const ShapeSpec& spec();
  Aabb bounds() const override;
  template <class T>
  T f(const Vec3<T>& p, int seed) const;
};

// Axis-aligned box of full `size` = [x, y, z]. Exact.
class Box final : public Primitive<Box> {
 public:
  explicit Box(const Eigen::Vector3d& size);
  explicit Box(const std::vector<double>& values) { init(values); }
  static const ShapeSpec& spec();
  Aabb bounds() const override;
  template <class T>
  T f(const Vec3<T>& p, int seed) const;
};

// Solid cylinder of `radius`, z in [-height/2, height/2]. Exact.
class Cylinder final : public Primitive<Cylinder> {
 public:
  Cylinder(double radius, double height);
  explicit Cylinder(const std::vector<double>& values) { init(values); }
  static const ShapeSpec& spec();
  Aabb bounds() const override;
  template <class T>
  T f(const Vec3<T>& p, int seed) const;
};

// Solid cone: base disc of `radius` at z = -height/2, apex at z = +height/2. Exact.
class Cone final : public Primitive<Cone> {
 public:
  Cone(double radius, double height);
  explicit Cone(const std::vector<double>& values) { init(values); }
  static const ShapeSpec& spec();
  Aabb bounds() const override;
  template <class T>
  T f(const Vec3<T>& p, int seed) const;
};

// Capped cone (frustum), z in [-height/2, height/2], `r_bottom` at the bottom and `r_top` at the
// top (either may be the larger; not both zero). Exact.
class CappedCone final : public Primitive<CappedCone> {
 public:
  CappedCone(double height, double r_bottom, double r_top);
  explicit CappedCone(const std::vector<double>& values) { init(values); }
  static const ShapeSpec& spec();
  Aabb bounds() const override;
  template <class T>
  T f(const Vec3<T>& p, int seed) const;

 protected:
  void validate(const std::vector<double>& v) const override;
};

// Torus in the xy plane: `major_radius` R of the centre circle, `minor_radius` r < R of the tube.
// Exact.
class Torus final : public Primitive<Torus> {
 public:
  Torus(double major_radius, double minor_radius);
  explicit Torus(const std::vector<double>& values) { init(values); }
  static const ShapeSpec& spec();
  Aabb bounds() const override;
  template <class T>
  T f(const Vec3<T>& p, int seed) const;

 protected:
  void validate(const std::vector<double>& v) const override;
};

// Half-space {p : n . p / |n| < offset}: solid below the plane with (not necessarily unit)
// `normal` n at signed distance `offset` from the origin. Exact.
class Plane final : public Primitive<Plane> {
 public:
  Plane(const Eigen::Vector3d& normal, double offset);
  explicit Plane(const std::vector<double>& values) { init(values); }
  static const ShapeSpec& spec();
  template <class T>
  T f(const Vec3<T>& p, int seed) const;

 protected:
  void validate(const std::vector<double>& v) const override;
};

// Funnel: a cylinder of radius R and height H (z in [-H/2, H/2]) with a conical hole through it,
// radius r2 at the bottom and r1 > r2 at the top, r1 < R. Exact: the distance to its meridian
// profile, a trapezoid (sdf/shape_math.h, convex_polygon). Until the thirty-first session it was the
// bound max(cylinder, -capped cone) with the cone extended past both faces; the extensions' caps
// were surfaces that are not there (F = 0.02 m on the axis 2 cm under a 5 cm hole, against 0.055 m
// to the rim), which the SPH boundary and the model's features took for solid.
class Funnel final : public Primitive<Funnel> {
 public:
  Funnel(double R, double H, double r1, double r2);
  explicit Funnel(const std::vector<double>& values) { init(values); }
  static const ShapeSpec& spec();
  Aabb bounds() const override;
  template <class T>
  T f(const Vec3<T>& p, int seed) const;

 protected:
  void validate(const std::vector<double>& v) const override;
};

// Bowl: a spherical shell (centre at the origin) of mid-surface `radius`, wall half-thickness
// `thickness`, cut by the plane z = `cut` and open above it (-radius < cut < radius; cut > 0 is
// deeper than a hemisphere). Exact.
class Bowl final : public Primitive<Bowl> {
 public:
  Bowl(double radius, double cut, double thickness);
  explicit Bowl(const std::vector<double>& values) { init(values); }
  static const ShapeSpec& spec();
  Aabb bounds() const override;
  template <class T>
  T f(const Vec3<T>& p, int seed) const;

 protected:
  void validate(const std::vector<double>& v) const override;
};

// The walls of a container box [min, max]: the solid is everything OUTSIDE the box, so F > 0 is
// the distance to the nearest wall for points inside. Exact.
class Container final : public Primitive<Container> {
 public:
  Container(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi);
  explicit Container(const std::vector<double>& values) { init(values); }
  static const ShapeSpec& spec();
  template <class T>
  T f(const Vec3<T>& p, int seed) const;
  Eigen::Vector3d lo() const;
  Eigen::Vector3d hi() const;

 protected:
  void validate(const std::vector<double>& v) const override;
};

}  // namespace surfsup::sdf
