#pragma once
// Shared checks for Sdf implementations: derivatives vs central finite differences in double,
// and unit gradient norm for exact SDFs. Points where the function has a kink inside the
// finite-difference stencil are detected (two step sizes disagree) and skipped; each check
// asserts that most points were usable.
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <random>

#include "sdf/sdf.h"

namespace surfsup::sdf::testing {

inline Points random_points(int n, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Points p(n, 3);
  for (int i = 0; i < n; ++i)
    for (int k = 0; k < 3; ++k) p(i, k) = lo(k) + (hi(k) - lo(k)) * u(rng);
  return p;
}

inline double rel_err(double a, double b, double floor = 1e-3) {
  return std::abs(a - b) / std::max({std::abs(a), std::abs(b), floor});
}

// Central difference of a scalar function g(t) at 0 with step h, and a smoothness flag: the
// estimates with h and h/4 agree (no kink in the stencil).
template <class G>
bool central_fd(const G& g, double h, double& out) {
  const double d1 = (g(h) - g(-h)) / (2 * h);
  const double d2 = (g(h / 4) - g(-h / 4)) / (h / 2);
  out = d2;
  return rel_err(d1, d2) < 1e-6;
}

// Checks grad F, H u, dF/dtheta and u . d(grad F)/dtheta at the points against finite
// differences (relative error < tol), and that the batched vjp equals its definition.
inline void expect_derivatives_match_fd(const Sdf& f, const Points& p, double tol = 1e-6, double h = 1e-5) {
  const int n = static_cast<int>(p.rows());
  const int np = f.num_params();
  Eigen::VectorXd F;
  Points G, Hu;
  f.values_and_gradients(p, F, G);
  std::mt19937_64 rng(7);
  std::normal_distribution<double> nd;
  Points u(n, 3);
  for (int i = 0; i < n; ++i)
    for (int k = 0; k < 3; ++k) u(i, k) = nd(rng);
  f.hessian_times(p, u, Hu);
  Eigen::MatrixXd J, Jg;
  f.param_jacobian(p, J);
  f.param_grad_dot(p, u, Jg);

  Eigen::VectorXd F_only;
  f.values(p, F_only);
  int used = 0, smooth = 0;
  for (int i = 0; i < n; ++i) {
    EXPECT_NEAR(F_only(i), F(i), 1e-14 * std::max(1.0, std::abs(F(i))));
    const Vec3<double> x = p.row(i).transpose();
    const Vec3<double> ui = u.row(i).transpose();
    bool ok = true;
    double fd[3], hfd[3];
    for (int k = 0; k < 3 && ok; ++k) {
      ok = central_fd([&](double t) { Vec3<double> y = x; y(k) += t; return f.eval(y, -1); }, h, fd[k]);
    }
    // H u: directional derivative of the gradient along u.
    for (int k = 0; k < 3 && ok; ++k) {
      ok = central_fd(
          [&](double t) {
            Points y(1, 3);
            y.row(0) = (x + t * ui).transpose();
            Eigen::VectorXd Fy;
            Points Gy;
            f.values_and_gradients(y, Fy, Gy);
            return Gy(0, k);
          },
          h, hfd[k]);
    }
    std::vector<double> dth(static_cast<std::size_t>(np)), dgth(static_cast<std::size_t>(np));
    Eigen::VectorXd theta0 = f.param_values();
    for (int j = 0; j < np && ok; ++j) {
      auto at = [&](double t, bool grad_dot) {
        Eigen::VectorXd th = theta0;
        th(j) += t;
        auto& mf = const_cast<Sdf&>(f);
        mf.set_params(th);
        Points y(1, 3);
        y.row(0) = x.transpose();
        Eigen::VectorXd Fy;
        Points Gy;
        f.values_and_gradients(y, Fy, Gy);
        mf.set_params(theta0);
        return grad_dot ? Gy.row(0).dot(ui.transpose()) : Fy(0);
      };
      const double hj = h * std::max(1.0, std::abs(theta0(j)));
      ok = central_fd([&](double t) { return at(t, false); }, hj, dth[static_cast<std::size_t>(j)]) &&
           central_fd([&](double t) { return at(t, true); }, hj, dgth[static_cast<std::size_t>(j)]);
    }
    if (!ok) continue;
    ++smooth;
    for (int k = 0; k < 3; ++k) {
      EXPECT_LT(rel_err(G(i, k), fd[k]), tol) << "grad[" << k << "] at point " << i << " (" << x.transpose() << ")";
      EXPECT_LT(rel_err(Hu(i, k), hfd[k]), tol) << "Hu[" << k << "] at point " << i << " (" << x.transpose() << ")";
    }
    for (int j = 0; j < np; ++j) {
      EXPECT_LT(rel_err(J(i, j), dth[static_cast<std::size_t>(j)]), tol)
          << "dF/d" << f.params()[static_cast<std::size_t>(j)].name << " at point " << i;
      EXPECT_LT(rel_err(Jg(i, j), dgth[static_cast<std::size_t>(j)]), tol)
          << "u.dgrad/d" << f.params()[static_cast<std::size_t>(j)].name << " at point " << i;
    }
    ++used;
  }
  EXPECT_GE(smooth, static_cast<int>(0.8 * n)) << "too many points with a kink in the stencil";
  EXPECT_GT(used, 0);

  // vjp == its definition from the pieces above.
  Eigen::VectorXd w(n);
  for (int i = 0; i < n; ++i) w(i) = nd(rng);
  Points dp = Points::Zero(n, 3);
  Eigen::VectorXd dth = Eigen::VectorXd::Ones(np);  // vjp adds: start from ones
  f.vjp(p, w, u, &dp, &dth);
  for (int i = 0; i < n; ++i)
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(dp(i, k), w(i) * G(i, k) + Hu(i, k), 1e-10 * (1 + std::abs(dp(i, k))));
  Eigen::VectorXd want = Eigen::VectorXd::Ones(np) + J.transpose() * w + Jg.transpose() * Eigen::VectorXd::Ones(n);
  for (int j = 0; j < np; ++j) EXPECT_NEAR(dth(j), want(j), 1e-9 * (1 + std::abs(want(j))));
}

// |grad F| == 1 within tol at every point (for exact SDFs, away from the medial axis).
inline void expect_unit_gradient(const Sdf& f, const Points& p, double tol = 1e-6) {
  Eigen::VectorXd F;
  Points G;
  f.values_and_gradients(p, F, G);
  for (int i = 0; i < p.rows(); ++i) EXPECT_NEAR(G.row(i).norm(), 1.0, tol) << "at " << p.row(i);
}

}  // namespace surfsup::sdf::testing
