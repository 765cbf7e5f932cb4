#pragma once
// Templated closed-form SDFs of the primitives in their local frame (centred at the origin, axis
// z), for any scalar of sdf/scalar.h. The formulas follow the well-known exact constructions
// (distance to a box, to a solid of revolution via its 2-D profile q = (|p.xy|, p.z)).
#include <array>
#include <cstddef>

#include "sdf/scalar.h"

// Written component-wise (no Eigen arithmetic on Jets) and with cst<T>() constants, so nested
// Jets work.

namespace surfsup::sdf::shape {

template <class T>
T sphere(const Vec3<T>& p, const T& r) {
  return norm3(p(0), p(1), p(2)) - r;
}

// Box with half-extents h. Exact.
template <class T>
T box(const Vec3<T>& p, const Vec3<T>& h) {
  Vec3<T> q;
  for (int k = 0; k < 3; ++k) q(k) = sabs(p(k)) - h(k);
  T outside = norm3(smax(q(0), cst<T>(0.0)), smax(q(1), cst<T>(0.0)), smax(q(2), cst<T>(0.0)));
  T inside = smin(smax(q(0), smax(q(1), q(2))), cst<T>(0.0));
  return outside + inside;
}

// Cylinder of radius r, z in [-hh, hh]. Exact.
template <class T>
T cylinder(const Vec3<T>& p, const T& r, const T& hh) {
  T dx = norm2(p(0), p(1)) - r;
  T dz = sabs(p(2)) - hh;
  return smin(smax(dx, dz), cst<T>(0.0)) + norm2(smax(dx, cst<T>(0.0)), smax(dz, cst<T>(0.0)));
}

// Capped cone, z in [-hh, hh], radius rb at the bottom and rt at the top. Exact.
template <class T>
T capped_cone(const Vec3<T>& p, const T& hh, const T& rb, const T& rt) {
  const T qx = norm2(p(0), p(1));
  const T& qz = p(2);
  const T k2x = rt - rb, k2z = cst<T>(2.0) * hh;  // profile direction, bottom rim to top rim
  const T& cap_r = val(qz) < 0 ? rb : rt;
  const T cax = qx - smin(qx, cap_r), caz = sabs(qz) - hh;  // to the nearer cap disc
  const T s = clamp(T(((rt - qx) * k2x + (hh - qz) * k2z) / (k2x * k2x + k2z * k2z)), 0.0, 1.0);
  const T cbx = qx - rt + k2x * s, cbz = qz - hh + k2z * s;  // to the slanted side
  const T d = safe_sqrt(smin(T(cax * cax + caz * caz), T(cbx * cbx + cbz * cbz)));
  return (val(cbx) < 0 && val(caz) < 0) ? T(-d) : d;
}

// Signed distance, in the plane, to the convex polygon with vertices v (counter-clockwise): the
// distance to the nearest edge, negative inside. Exact; its gradient is continuous outside.
template <class T, std::size_t N>
T convex_polygon(const T& x, const T& y, const std::array<Vec2<T>, N>& v) {
  T d2 = cst<T>(0.0);
  bool inside = true;
  for (std::size_t i = 0; i < N; ++i) {
    const Vec2<T>& a = v[i];
    const Vec2<T>& b = v[(i + 1) % N];
    const T ex = b(0) - a(0), ey = b(1) - a(1), wx = x - a(0), wy = y - a(1);
    const T t = clamp(T((wx * ex + wy * ey) / (ex * ex + ey * ey)), 0.0, 1.0);
    const T dx = wx - ex * t, dy = wy - ey * t;
    const T e2 = dx * dx + dy * dy;
    if (i == 0 || val(e2) < val(d2)) d2 = e2;
    if (val(ex * wy - ey * wx) < 0) inside = false;  // right of an edge: outside
  }
  const T d = safe_sqrt(d2);
  return inside ? T(-d) : d;
}

// Torus in the xy plane, major radius R, minor radius r. Exact.
template <class T>
T torus(const Vec3<T>& p, const T& R, const T& r) {
  return norm2(T(norm2(p(0), p(1)) - R), p(2)) - r;
}

// Spherical shell of radius r and half-thickness t, cut by the plane z = h (the part below it
// kept): a bowl opening upwards. Exact (distance to the rim circle or to the sphere).
template <class T>
T cut_hollow_sphere(const Vec3<T>& p, const T& r, const T& h, const T& t) {
  using std::sqrt;
  T w = sqrt(T(r * r - h * h));
  T qx = norm2(p(0), p(1));
  const T& qz = p(2);
  T d = val(h * qx) < val(w * qz) ? norm2(T(qx - w), T(qz - h)) : sabs(T(norm3(p(0), p(1), p(2)) - r));
  return d - t;
}

}  // namespace surfsup::sdf::shape
