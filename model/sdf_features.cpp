#include "model/sdf_features.h"

#include <cmath>

#include "core/error.h"

namespace surfsup::model {

using Eigen::Index;

SdfFeatureSampler::SdfFeatureSampler(double stencil) : stencil_(stencil) {
  if (!(stencil >= 0) || !std::isfinite(stencil)) fail("sdf_gradient_stencil = {} m must be >= 0 and finite", stencil);
}

void SdfFeatureSampler::fill_points(const Positions& x) {
  const Index n = x.rows();
  points_.resize(7 * n, 3);
  for (Index i = 0; i < n; ++i) {
    for (Index k = 0; k < 7; ++k) points_.row(7 * i + k) = x.row(i);
    for (int d = 0; d < 3; ++d) {
      points_(7 * i + 1 + 2 * d, d) += stencil_;
      points_(7 * i + 2 + 2 * d, d) -= stencil_;
    }
  }
}

void SdfFeatureSampler::sample(const sdf::Sdf& surface, const Positions& x, Eigen::VectorXd& F, Positions& g) {
  if (stencil_ == 0) {
    surface.values_and_gradients(x, F, g);
    return;
  }
  fill_points(x);
  surface.values(points_, values_);  // one batch: a neural SDF's GEMMs see all 7 N points at once
  const Index n = x.rows();
  F.resize(n);
  g.resize(n, 3);
  const double inv = 1.0 / (2 * stencil_);
  for (Index i = 0; i < n; ++i) {
    F[i] = values_[7 * i];
    for (int d = 0; d < 3; ++d) g(i, d) = (values_[7 * i + 1 + 2 * d] - values_[7 * i + 2 + 2 * d]) * inv;
  }
}

void SdfFeatureSampler::vjp(const sdf::Sdf& surface, const Positions& x, const Eigen::VectorXd& dL_dF,
                            const Positions& dL_dg, Positions* dL_dx, Eigen::VectorXd* dL_dtheta,
                            const std::vector<int>& which) {
  const Index n = x.rows();
  if (dL_dF.size() != n || dL_dg.rows() != n)
    fail("SdfFeatureSampler::vjp: {} and {} adjoint rows for {} points", dL_dF.size(), dL_dg.rows(), n);
  if (stencil_ == 0) {
    surface.vjp(x, dL_dF, dL_dg, dL_dx, dL_dtheta, which);
    return;
  }
  // g is linear in the 7 values of each point: dL/dF(x) = dL_dF, dL/dF(x +- h e_d) = +- dL_dg_d / (2 h).
  fill_points(x);
  const double inv = 1.0 / (2 * stencil_);
  dL_dvalues_.resize(7 * n);
  for (Index i = 0; i < n; ++i) {
    dL_dvalues_[7 * i] = dL_dF[i];
    for (int d = 0; d < 3; ++d) {
      dL_dvalues_[7 * i + 1 + 2 * d] = dL_dg(i, d) * inv;
      dL_dvalues_[7 * i + 2 + 2 * d] = -dL_dg(i, d) * inv;
    }
  }
  zero_.setZero(7 * n, 3);
  Positions* dp = nullptr;
  if (dL_dx) {
    dL_dpoints_.setZero(7 * n, 3);
    dp = &dL_dpoints_;
  }
  surface.vjp(points_, dL_dvalues_, zero_, dp, dL_dtheta, which);
  if (!dL_dx) return;
  for (Index i = 0; i < n; ++i) {
    for (Index k = 0; k < 7; ++k) dL_dx->row(i) += dL_dpoints_.row(7 * i + k);
  }
}

std::size_t SdfFeatureSampler::workspace_bytes() const {
  const auto bytes = [](const auto& m) { return static_cast<std::size_t>(m.size()) * sizeof(double); };
  return bytes(points_) + bytes(zero_) + bytes(dL_dpoints_) + bytes(values_) + bytes(dL_dvalues_);
}

}  // namespace surfsup::model
