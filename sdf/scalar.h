#pragma once
// Scalar types and small templated math for analytic SDFs (DESIGN.md, sdf/).
//
// Analytic shapes are written once, templated on the scalar T, and evaluated with:
//   double                      F(p)
//   Jet3  = Jet<double, 3>      F and grad_p F
//   Jet13 = Jet<Jet<double,1>,3> outer part: d/dp; inner part: one direction — either a vector u
//                               (gives H u and grad F . u) or one parameter theta_j (gives
//                               dF/dtheta_j and d(grad F)/dtheta_j).
// Derivatives are therefore exact (forward-mode AD), never finite differences.
// Branches compare plain values (val(x)); kinks follow the branch that is taken.
#include <ceres/jet.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>

namespace surfsup::sdf {

using Jet1 = ceres::Jet<double, 1>;
using Jet3 = ceres::Jet<double, 3>;
using Jet13 = ceres::Jet<Jet1, 3>;

template <class T>
using Vec3 = Eigen::Matrix<T, 3, 1>;
template <class T>
using Vec2 = Eigen::Matrix<T, 2, 1>;

// The plain double value of a (possibly nested) scalar.
inline double val(double x) { return x; }
template <class T, int N>
double val(const ceres::Jet<T, N>& x) {
  return val(x.a);
}

// A constant of scalar type T (zero derivatives). Needed because nested Jets have no implicit
// conversion from double: write cst<T>(0.5), never T(0.5), in templated shape code.
template <class T>
struct Constant {
  static T make(double x) { return T(x); }
};
template <class U, int N>
struct Constant<ceres::Jet<U, N>> {
  static ceres::Jet<U, N> make(double x) { return ceres::Jet<U, N>(Constant<U>::make(x)); }
};
template <class T>
T cst(double x) {
  return Constant<T>::make(x);
}

// True for scalar types that can carry a seeded parameter derivative (inner part of Jet13).
template <class T>
inline constexpr bool kCanSeed = std::is_same_v<T, Jet13>;

// A constant (no derivative) or, if `seeded`, a value whose inner derivative is 1.
// Only Jet13 can be seeded; callers guarantee `seeded` is false for other types.
template <class T>
T make_param(double v, bool seeded) {
  if constexpr (kCanSeed<T>) {
    return seeded ? T(Jet1(v, 0)) : cst<T>(v);
  } else {
    (void)seeded;
    return cst<T>(v);
  }
}

template <class T>
T smin(const T& a, const T& b) {
  return val(a) <= val(b) ? a : b;
}
template <class T>
T smax(const T& a, const T& b) {
  return val(a) >= val(b) ? a : b;
}
template <class T>
T sabs(const T& a) {
  return val(a) < 0 ? T(-a) : a;
}
template <class T>
T clamp(const T& x, double lo, double hi) {
  if (val(x) < lo) return cst<T>(lo);
  if (val(x) > hi) return cst<T>(hi);
  return x;
}
// sqrt with a zero derivative at exactly 0 (where the true derivative is unbounded). Used for
// norms: the gradient of |q| at q = 0 is taken as 0.
template <class T>
T safe_sqrt(const T& x) {
  using std::sqrt;
  if (val(x) <= 0) return cst<T>(0.0) * x;  // zero value and zero derivatives, keeps the type
  return sqrt(x);
}
template <class T>
T norm2(const T& x, const T& y) {
  return safe_sqrt(T(x * x + y * y));
}
template <class T>
T norm3(const T& x, const T& y, const T& z) {
  return safe_sqrt(T(x * x + y * y + z * z));
}
template <class T>
T dot2(const Vec2<T>& a, const Vec2<T>& b) {
  return a(0) * b(0) + a(1) * b(1);
}

}  // namespace surfsup::sdf
