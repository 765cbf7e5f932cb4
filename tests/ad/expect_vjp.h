#pragma once
// Test support for ad/: expect_vjp_matches_fd wraps ad::check_vjp_against_fd in GoogleTest
// expectations (relative error < 1e-6 by default), plus helpers to move between flat vectors and
// row-major matrices. The operands and parameters of an op under test are packed as the slices of
// a ParamBuffer<double>, and each slice is checked on its own.
#include <algorithm>
#include <cstdint>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <fmt/format.h>
#include <gtest/gtest.h>

#include "ad/gradcheck.h"
#include "ad/params.h"
#include "ad/types.h"

namespace surfsup::ad::test {

inline constexpr double kVjpTolerance = 1e-6;

inline GradcheckReport expect_vjp_matches_fd(const GradcheckFunction& f, const GradcheckVjp& vjp,
                                             const Eigen::VectorXd& x, GradcheckOptions options = {},
                                             double tolerance = kVjpTolerance) {
  const GradcheckReport r = check_vjp_against_fd(f, vjp, x, options);
  EXPECT_GT(r.num_compared, 0);
  EXPECT_LT(r.max_rel_error, tolerance)
      << (r.full_jacobian ? "full Jacobian " : "random directions ") << r.m << "x" << r.n
      << ": worst at " << r.where << ": vjp " << r.vjp_value << " vs finite differences "
      << r.fd_value;
  return r;
}

// An op or module as a function of the slices of a buffer (its operands and parameters), with its
// VJP: dL_dat is a zeroed buffer of at's layout, into which the VJP adds J^T w.
using BufferFunction = std::function<Eigen::VectorXd(const ParamBuffer<double>& at)>;
using BufferVjp = std::function<void(const ParamBuffer<double>& at, const Eigen::VectorXd& w,
                                     ParamBuffer<double>& dL_dat)>;

// Checks the VJP against finite differences for every slice of `at` in turn (the others held
// fixed), so inputs and parameters are each held to the tolerance on their own scale. Slices named
// in `skip` are left out (one whose true Jacobian is zero, where the relative error is undefined:
// the caller checks it another way).
inline void expect_vjp_matches_fd(const ParamBuffer<double>& at, const BufferFunction& f,
                                  const BufferVjp& vjp, GradcheckOptions options = {},
                                  double tolerance = kVjpTolerance, const std::vector<std::string>& skip = {}) {
  for (const ParamSlice& s : at.slices()) {
    if (std::find(skip.begin(), skip.end(), s.name) != skip.end()) continue;
    SCOPED_TRACE("slice " + s.name);
    ParamBuffer<double> point = at;
    const auto set = [&](const Eigen::VectorXd& v) { point.values().segment(s.offset, s.size()) = v; };
    const GradcheckFunction f_slice = [&](const Eigen::VectorXd& v) {
      set(v);
      return f(point);
    };
    const GradcheckVjp vjp_slice = [&](const Eigen::VectorXd& v, const Eigen::VectorXd& w) {
      set(v);
      ParamBuffer<double> grad = point.zeros_like();
      vjp(point, w, grad);
      return Eigen::VectorXd(grad.values().segment(s.offset, s.size()));
    };
    options.input_name = [&s](Eigen::Index j) { return fmt::format("{}({}, {})", s.name, j / s.cols, j % s.cols); };
    expect_vjp_matches_fd(f_slice, vjp_slice, at.values().segment(s.offset, s.size()), options, tolerance);
  }
}

// The VJP-adds contract: running vjp twice into one buffer gives twice the gradient of one run.
inline void expect_vjp_adds(const ParamBuffer<double>& at, Eigen::Index m, const BufferVjp& vjp,
                            std::uint64_t seed = 7) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal;
  Eigen::VectorXd w(m);
  for (Eigen::Index i = 0; i < m; ++i) w[i] = normal(rng);
  ParamBuffer<double> once = at.zeros_like();
  vjp(at, w, once);
  ParamBuffer<double> twice = at.zeros_like();
  vjp(at, w, twice);
  vjp(at, w, twice);
  for (const ParamSlice& s : at.slices()) {
    SCOPED_TRACE("slice " + s.name);
    const auto g1 = once.view(s.name);
    const auto g2 = twice.view(s.name);
    ASSERT_GT(g1.cwiseAbs().maxCoeff(), 0.0) << "no gradient to compare";
    EXPECT_LE((g2 - 2 * g1).cwiseAbs().maxCoeff(), 1e-12 * g1.cwiseAbs().maxCoeff());
  }
}

inline Eigen::VectorXd flat(const Mat<double>& m) {
  return Eigen::Map<const Eigen::VectorXd>(m.data(), m.size());
}

// A rows x cols view of v (which must outlive it).
inline Eigen::Map<const Mat<double>> as_mat(const Eigen::VectorXd& v, Eigen::Index rows, Eigen::Index cols) {
  return {v.data(), rows, cols};
}

// Uniform(-1, 1) entries.
template <class T>
Mat<T> random_mat(Eigen::Index rows, Eigen::Index cols, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Mat<T> m(rows, cols);
  for (Eigen::Index k = 0; k < m.size(); ++k) m.data()[k] = static_cast<T>(u(rng));
  return m;
}

// Random values, every one at least `gap` from 0 (inputs kept away from ReLU kinks).
inline Mat<double> random_away_from_zero(Eigen::Index rows, Eigen::Index cols, double gap,
                                         std::mt19937_64& rng) {
  Mat<double> m = random_mat<double>(rows, cols, rng);
  for (Eigen::Index k = 0; k < m.size(); ++k) {
    double& v = m.data()[k];
    v = v < 0 ? v - gap : v + gap;
  }
  return m;
}

inline void fill_random(ParamBuffer<double>& buffer, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (Eigen::Index k = 0; k < buffer.size(); ++k) buffer.values()[k] = u(rng);
}

// Largest |a - b| relative to the largest |b|.
template <class A, class B>
double max_rel_diff(const A& a, const B& b) {
  return (a - b).cwiseAbs().maxCoeff() / std::max(b.cwiseAbs().maxCoeff(), 1e-300);
}

}  // namespace surfsup::ad::test
