#pragma once
// Cubic spline kernel (Monaghan 1992) in 3-D with compact support h (SPlisHSPlasH's
// "support radius"; surfsup uses h = 4 r for particle radius r):
//   q = |x| / h,  W = k (6 q^3 - 6 q^2 + 1) for q <= 1/2,  W = 2 k (1 - q)^3 for 1/2 < q <= 1,
//   W = 0 beyond, with k = 8 / (pi h^3) so that the integral of W over R^3 is 1.
// grad W(x) points along -x (W decreases away from the centre).
#include <Eigen/Core>
#include <cmath>
#include <numbers>

namespace surfsup::sph {

class CubicKernel {
 public:
  explicit CubicKernel(double support)
      : h_(support), inv_h_(1.0 / support), k_(8.0 / (std::numbers::pi * support * support * support)),
        l_(48.0 / (std::numbers::pi * support * support * support)) {}

  double support() const { return h_; }
  double w_zero() const { return k_; }

  // W as a function of the distance r >= 0.
  double w(double r) const {
    const double q = r * inv_h_;
    if (q > 1.0) return 0.0;
    if (q <= 0.5) return k_ * (6.0 * q * q * q - 6.0 * q * q + 1.0);
    const double a = 1.0 - q;
    return 2.0 * k_ * a * a * a;
  }
  // dW/dr at distance r (<= 0).
  double dw(double r) const {
    const double q = r * inv_h_;
    if (q > 1.0) return 0.0;
    if (q <= 0.5) return l_ * inv_h_ * q * (3.0 * q - 2.0);
    const double a = 1.0 - q;
    return -l_ * inv_h_ * a * a;
  }
  // grad W at offset x (zero at x = 0 and beyond the support).
  Eigen::Vector3d grad(const Eigen::Vector3d& x) const {
    const double r = x.norm();
    if (r <= 1e-12 * h_ || r > h_) return Eigen::Vector3d::Zero();
    return (dw(r) / r) * x;
  }

 private:
  double h_, inv_h_, k_, l_;
};

}  // namespace surfsup::sph
