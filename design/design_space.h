#pragma once
// DesignSpace: the optimiser's variables over a shape's parameters (DESIGN.md, design/).
//
// The free parameters theta (physical units, ParameterSpec order) are a subset of the design
// surface's flat Sdf parameter list; the others stay at the surface's values. The optimiser sees
// x = theta / scale (per parameter), with bounds lower / scale <= x <= upper / scale, and the
// linear constraints a . theta >= b as (a * scale) . x >= b. Gradients transform as
// df/dx = scale * df/dtheta.
//
// apply() writes theta into an Sdf; it throws Error (from Sdf::set_params) if the values break a
// shape constraint beyond the bounds (e.g. funnel r2 < r1): the Objective records that as a failed
// evaluation, not as an input error.
#include <string>
#include <vector>

#include <Eigen/Core>

#include "design/problem.h"
#include "sdf/sdf.h"

namespace surfsup::design {

class DesignSpace {
 public:
  // `full_start`: the surface's full parameter vector (the fixed values). Error if a spec's
  // sdf_index is outside it.
  DesignSpace(std::vector<ParameterSpec> params, std::vector<LinearConstraintSpec> linear, Eigen::VectorXd full_start);
  // From a problem's design section (full_start from its surface).
  explicit DesignSpace(const DesignSpec& spec);

  int dim() const { return static_cast<int>(params_.size()); }
  const std::vector<ParameterSpec>& params() const { return params_; }
  std::vector<std::string> names() const;
  const std::vector<LinearConstraintSpec>& linear() const { return linear_; }

  Eigen::VectorXd scale() const;
  Eigen::VectorXd theta_lower() const;
  Eigen::VectorXd theta_upper() const;
  Eigen::VectorXd x_lower() const { return to_x(theta_lower()); }
  Eigen::VectorXd x_upper() const { return to_x(theta_upper()); }
  Eigen::VectorXd to_x(const Eigen::VectorXd& theta) const;
  Eigen::VectorXd to_theta(const Eigen::VectorXd& x) const;
  // df/dx from df/dtheta (and the inverse).
  Eigen::VectorXd grad_to_x(const Eigen::VectorXd& df_dtheta) const { return df_dtheta.cwiseProduct(scale()); }

  // Linear constraints in x: rows of A (m x dim) and b, A x >= b.
  Eigen::MatrixXd linear_A_x() const;
  Eigen::VectorXd linear_b() const;
  // Largest violation max_j (b_j - a_j . theta) over the linear constraints and the bounds
  // (0 if feasible), in theta units.
  double violation(const Eigen::VectorXd& theta) const;

  // The full Sdf parameter vector with theta set.
  Eigen::VectorXd full_params(const Eigen::VectorXd& theta) const;
  // Sets theta on `surface` (built from the same spec). Throws Error as Sdf::set_params.
  void apply(const Eigen::VectorXd& theta, sdf::Sdf& surface) const;
  // Indices of the free parameters in the surface's flat list.
  std::vector<int> sdf_indices() const;

 private:
  std::vector<ParameterSpec> params_;
  std::vector<LinearConstraintSpec> linear_;
  Eigen::VectorXd full_start_;
};

}  // namespace surfsup::design
