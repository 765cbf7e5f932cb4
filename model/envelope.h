#pragma once
// The smooth cutoff of a message's weight in the aggregation (DimeNet's polynomial envelope,
// Gasteiger et al. 2020, with p = 5), as a function of x = |d| / R:
//   u(x) = 1 - 21 x^5 + 35 x^6 - 15 x^7 for 0 <= x < 1, and 0 for x >= 1,
//   u'(x) = -105 x^4 (1 - x)^2.
// u(0) = 1 with u'(0) = 0 (self-edges weigh 1); u, u' and u'' vanish at x = 1, so an edge that
// enters or leaves the radius graph at |d| = R changes nothing, and a step stays C2 in the
// positions there. Templated on the scalar (float, double, Jets).
namespace surfsup::model {

template <class T>
T edge_envelope(const T& x) {
  if (!(x < T(1))) return T(0);
  const T x2 = x * x, x5 = x2 * x2 * x;
  return T(1) + x5 * (T(-21) + x * (T(35) - T(15) * x));
}

template <class T>
T edge_envelope_derivative(const T& x) {
  if (!(x < T(1))) return T(0);
  const T x2 = x * x, one_minus = T(1) - x;
  return T(-105) * x2 * x2 * one_minus * one_minus;
}

}  // namespace surfsup::model
