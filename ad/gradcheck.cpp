#include "ad/gradcheck.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

#include <Eigen/Core>
#include <fmt/format.h>

#include "core/error.h"

namespace surfsup::ad {
namespace {

using Eigen::Index;
using Eigen::MatrixXd;
using Eigen::VectorXd;

constexpr double kTiny = std::numeric_limits<double>::min();

double rel_error(double a, double b, double floor) {
  return std::abs(a - b) / std::max({std::abs(a), std::abs(b), floor, kTiny});
}

VectorXd eval(const GradcheckFunction& f, const VectorXd& x, Index m) {
  VectorXd y = f(x);
  if (y.size() != m) fail("gradcheck: f returned {} values, expected {}", y.size(), m);
  return y;
}

VectorXd eval_vjp(const GradcheckVjp& vjp, const VectorXd& x, const VectorXd& w) {
  VectorXd g = vjp(x, w);
  if (g.size() != x.size()) fail("gradcheck: vjp returned {} values, expected {}", g.size(), x.size());
  return g;
}

// J v by the fourth-order central stencil
//   (8 (f(x + hv) - f(x - hv)) - (f(x + 2hv) - f(x - 2hv))) / 12h,
// truncation error O(h^4), so h can be large enough that rounding in f hardly matters.
VectorXd central_difference(const GradcheckFunction& f, const VectorXd& x, const VectorXd& v, double h,
                            Index m) {
  const VectorXd d1 = eval(f, x + h * v, m) - eval(f, x - h * v, m);
  const VectorXd d2 = eval(f, x + 2 * h * v, m) - eval(f, x - 2 * h * v, m);
  return (8 * d1 - d2) / (12 * h);
}

std::string input_label(const GradcheckOptions& options, Index j) {
  return options.input_name ? fmt::format("{} ({})", j, options.input_name(j)) : fmt::format("{}", j);
}

void check_full(const GradcheckFunction& f, const GradcheckVjp& vjp, const VectorXd& x,
                const GradcheckOptions& options, GradcheckReport& report) {
  const Index n = report.n;
  const Index m = report.m;
  MatrixXd j_fd(m, n);
  for (Index j = 0; j < n; ++j) {
    const double h = options.rel_step * std::max(1.0, std::abs(x[j]));
    VectorXd dir = VectorXd::Zero(n);
    dir[j] = 1.0;
    j_fd.col(j) = central_difference(f, x, dir, h, m);
  }
  MatrixXd j_vjp(m, n);
  for (Index i = 0; i < m; ++i) j_vjp.row(i) = eval_vjp(vjp, x, VectorXd::Unit(m, i)).transpose();

  const double scale = std::max(j_fd.cwiseAbs().maxCoeff(), j_vjp.cwiseAbs().maxCoeff());
  const double floor = options.floor_rel * scale;
  report.num_compared = m * n;
  for (Index i = 0; i < m; ++i) {
    for (Index j = 0; j < n; ++j) {
      const double e = rel_error(j_vjp(i, j), j_fd(i, j), floor);
      if (e > report.max_rel_error || report.where.empty()) {
        report.max_rel_error = e;
        report.vjp_value = j_vjp(i, j);
        report.fd_value = j_fd(i, j);
        report.where = fmt::format("J({}, {})", i, input_label(options, j));
      }
    }
  }
}

void check_directions(const GradcheckFunction& f, const GradcheckVjp& vjp, const VectorXd& x,
                      const GradcheckOptions& options, GradcheckReport& report) {
  std::mt19937_64 rng(options.seed);
  std::normal_distribution<double> normal;
  const auto gaussian = [&](Index size) {
    VectorXd v(size);
    for (Index k = 0; k < size; ++k) v[k] = normal(rng);
    return v;
  };
  const double h = options.rel_step * std::max(1.0, x.cwiseAbs().maxCoeff());
  for (int d = 0; d < options.num_directions; ++d) {
    VectorXd v = gaussian(report.n);
    v /= v.norm();
    const VectorXd w = gaussian(report.m);
    const VectorXd g = eval_vjp(vjp, x, w);
    const VectorXd jv = central_difference(f, x, v, h, report.m);
    const double a = v.dot(g);
    const double b = w.dot(jv);
    const double floor = options.floor_rel * std::max(g.norm(), w.norm() * jv.norm());
    const double e = rel_error(a, b, floor);
    ++report.num_compared;
    if (e > report.max_rel_error || report.where.empty()) {
      report.max_rel_error = e;
      report.vjp_value = a;
      report.fd_value = b;
      report.where = fmt::format("direction {}", d);
    }
  }
}

}  // namespace

GradcheckReport check_vjp_against_fd(const GradcheckFunction& f, const GradcheckVjp& vjp,
                                     const Eigen::VectorXd& x, const GradcheckOptions& options) {
  GradcheckReport report;
  report.n = x.size();
  report.m = f(x).size();
  if (report.n == 0 || report.m == 0) fail("gradcheck: empty input ({}) or output ({})", report.n, report.m);
  report.full_jacobian = report.n * report.m <= options.max_full_entries;
  if (report.full_jacobian) {
    check_full(f, vjp, x, options, report);
  } else {
    if (options.num_directions <= 0) fail("gradcheck: num_directions is {}, must be > 0", options.num_directions);
    check_directions(f, vjp, x, options, report);
  }
  return report;
}

}  // namespace surfsup::ad
