#include "design/design_space.h"

#include <algorithm>

#include "core/error.h"

namespace surfsup::design {

DesignSpace::DesignSpace(std::vector<ParameterSpec> params, std::vector<LinearConstraintSpec> linear,
                         Eigen::VectorXd full_start)
    : params_(std::move(params)), linear_(std::move(linear)), full_start_(std::move(full_start)) {
  for (const ParameterSpec& p : params_)
    if (p.sdf_index < 0 || p.sdf_index >= full_start_.size())
      fail("design parameter '{}': index {} is outside the surface's {} parameters", p.name, p.sdf_index,
           full_start_.size());
  for (const LinearConstraintSpec& c : linear_)
    if (c.a.size() != dim()) fail("linear constraint '{}': {} coefficients for {} parameters", c.text, c.a.size(), dim());
}

DesignSpace::DesignSpace(const DesignSpec& spec)
    : DesignSpace(spec.parameters, spec.linear, spec.make_surface()->param_values()) {}

std::vector<std::string> DesignSpace::names() const {
  std::vector<std::string> out;
  for (const auto& p : params_) out.push_back(p.name);
  return out;
}

Eigen::VectorXd DesignSpace::scale() const {
  Eigen::VectorXd s(dim());
  for (int i = 0; i < dim(); ++i) s[i] = params_[static_cast<std::size_t>(i)].scale;
  return s;
}
Eigen::VectorXd DesignSpace::theta_lower() const {
  Eigen::VectorXd s(dim());
  for (int i = 0; i < dim(); ++i) s[i] = params_[static_cast<std::size_t>(i)].lower;
  return s;
}
Eigen::VectorXd DesignSpace::theta_upper() const {
  Eigen::VectorXd s(dim());
  for (int i = 0; i < dim(); ++i) s[i] = params_[static_cast<std::size_t>(i)].upper;
  return s;
}
Eigen::VectorXd DesignSpace::to_x(const Eigen::VectorXd& theta) const { return theta.cwiseQuotient(scale()); }
Eigen::VectorXd DesignSpace::to_theta(const Eigen::VectorXd& x) const { return x.cwiseProduct(scale()); }

Eigen::MatrixXd DesignSpace::linear_A_x() const {
  Eigen::MatrixXd A(static_cast<Eigen::Index>(linear_.size()), dim());
  const Eigen::VectorXd s = scale();
  for (std::size_t j = 0; j < linear_.size(); ++j) A.row(static_cast<Eigen::Index>(j)) = linear_[j].a.cwiseProduct(s).transpose();
  return A;
}
Eigen::VectorXd DesignSpace::linear_b() const {
  Eigen::VectorXd b(static_cast<Eigen::Index>(linear_.size()));
  for (std::size_t j = 0; j < linear_.size(); ++j) b[static_cast<Eigen::Index>(j)] = linear_[j].lower;
  return b;
}

double DesignSpace::violation(const Eigen::VectorXd& theta) const {
  double v = 0;
  for (const auto& c : linear_) v = std::max(v, c.lower - c.a.dot(theta));
  v = std::max(v, (theta_lower() - theta).maxCoeff());
  v = std::max(v, (theta - theta_upper()).maxCoeff());
  return v;
}

Eigen::VectorXd DesignSpace::full_params(const Eigen::VectorXd& theta) const {
  if (theta.size() != dim()) fail("design: {} values for {} free parameters", theta.size(), dim());
  Eigen::VectorXd full = full_start_;
  for (int i = 0; i < dim(); ++i) full[params_[static_cast<std::size_t>(i)].sdf_index] = theta[i];
  return full;
}

void DesignSpace::apply(const Eigen::VectorXd& theta, sdf::Sdf& surface) const {
  if (surface.num_params() != full_start_.size())
    fail("design: the surface has {} parameters, the design space {}", surface.num_params(), full_start_.size());
  surface.set_params(full_params(theta));
}

std::vector<int> DesignSpace::sdf_indices() const {
  std::vector<int> out;
  for (const auto& p : params_) out.push_back(p.sdf_index);
  return out;
}

}  // namespace surfsup::design
