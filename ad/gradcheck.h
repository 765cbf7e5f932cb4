#pragma once
// Gradient check: a VJP against central finite differences, in double.
//
// f maps x in R^n to R^m; vjp(x, w) returns J(x)^T w in R^n for a cotangent w in R^m.
//  - Full Jacobian (when n * m <= options.max_full_entries): J is built column by column from
//    finite differences along e_j and row by row from vjp(x, e_i), and every entry is compared.
//  - Otherwise options.num_directions random probes: unit direction v, Gaussian cotangent w,
//    compare v . vjp(x, w) with w . (J v)_fd.
// Finite differences use the fourth-order central stencil
//   J v ~ (8 (f(x + hv) - f(x - hv)) - (f(x + 2hv) - f(x - 2hv))) / 12h,
// h_j = rel_step * max(1, |x_j|) (full), h = rel_step * max(1, max_j |x_j|) (directions). The
// truncation error is O(h^4), so h = 1e-4 leaves little of either truncation or rounding: the ad/
// tests' worst entries sit near 5e-9, where the two-point stencil (h = 1e-6) gave up to 2e-7. A
// kink (ReLU) within 2h of the point spoils the check: test where ReLU inputs are farther from 0.
// Relative error of a pair (a from the VJP, b from finite differences):
//   |a - b| / max(|a|, |b|, floor),
// floor = floor_rel * (largest |entry| of either Jacobian) in full mode, and
// floor = floor_rel * max(|vjp(x, w)| |v|, |w| |(J v)_fd|) per probe, so entries that are zero
// up to rounding are not divided by rounding noise, while any error on the scale of the Jacobian
// itself still shows. The report holds the largest error and where it is.
#include <cstdint>
#include <functional>
#include <string>

#include <Eigen/Core>

namespace surfsup::ad {

using GradcheckFunction = std::function<Eigen::VectorXd(const Eigen::VectorXd& x)>;
using GradcheckVjp = std::function<Eigen::VectorXd(const Eigen::VectorXd& x, const Eigen::VectorXd& w)>;

struct GradcheckOptions {
  double rel_step = 1e-4;
  double floor_rel = 1e-3;
  Eigen::Index max_full_entries = Eigen::Index{1} << 14;
  int num_directions = 16;
  std::uint64_t seed = 0x5eed;
  // Names input coordinate j in the report (e.g. "w(2, 3)"); may be empty.
  std::function<std::string(Eigen::Index j)> input_name;
};

struct GradcheckReport {
  bool full_jacobian = false;
  Eigen::Index n = 0;           // inputs
  Eigen::Index m = 0;           // outputs
  Eigen::Index num_compared = 0;  // Jacobian entries or probes
  double max_rel_error = 0;
  double vjp_value = 0;         // the worst pair
  double fd_value = 0;
  std::string where;            // "J(i, j)" with the input's name, or "direction k"
};

// Throws Error if f or vjp return vectors of inconsistent size.
GradcheckReport check_vjp_against_fd(const GradcheckFunction& f, const GradcheckVjp& vjp,
                                     const Eigen::VectorXd& x, const GradcheckOptions& options = {});

}  // namespace surfsup::ad
