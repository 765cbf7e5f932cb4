#pragma once
// DeepSdfShape: one member of a DeepSDF family (sdf/deep_sdf.h) as a surface whose design
// parameters are its latent code's entries z0 .. z<D-1> (issue "DeepSDF latent-code design").
// F(p) = F_family(p; z): the family's SIREN with the code folded into its first bias; outside the
// family's box as NeuralSdf (F(q) + |p - q|, q the nearest point of the box).
//
// Per point (the Sdf contract: Jets for Transform and CSG parents, and for the parameter
// derivatives of the base class) the network is evaluated in the scalar type, the seeded entry of
// z carrying its derivative. The batched methods are the fast path: values, gradients and Hessian
// products through the decoded NeuralSdf (rebuilt when the code changes), and vjp's dL_dtheta by
// one reverse pass over the forward-mode tangent (batched, in double):
//   J = sum_i dL_dF_i F(p_i) + dL_dgrad_i . grad F(p_i),   dJ/dz = W_z^T sum_i dJ_i / d(first bias).
// Exactness::kBound. TOML: { type = "deepsdf", family = "chairs.h5", start = "<training shape>" }
// or { ..., code = [z0, ...] }, optionally bound = B (each entry in [-B, B]; default 5 x the
// family's code_sigma, at least 1e-3); to_toml writes the current code.
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "sdf/deep_sdf.h"
#include "sdf/neural_sdf.h"
#include "sdf/sdf.h"

namespace surfsup::sdf {

class DeepSdfShape final : public SdfNode<DeepSdfShape> {
 public:
  // `file`: where the family is stored (for to_toml). Throws Error for a code of the wrong length,
  // a bound that is not positive, or a code outside the bounds.
  DeepSdfShape(std::shared_ptr<const DeepSdfFamily> family, std::string file, const Eigen::VectorXd& code, double bound);

  template <class T>
  T f(const Vec3<T>& p, int seed) const;

  std::string type() const override { return "deepsdf"; }
  Exactness exactness() const override { return Exactness::kBound; }
  toml::table to_toml() const override;
  Aabb bounds() const override;  // the family's box
  bool prefers_batches() const override { return true; }

  void values(const Points& p, Eigen::VectorXd& F) const override;
  void values_and_gradients(const Points& p, Eigen::VectorXd& F, Points& grad) const override;
  void hessian_times(const Points& p, const Points& u, Points& Hu) const override;
  void vjp(const Points& p, const Eigen::VectorXd& dL_dF, const Points& dL_dgrad, Points* dL_dp,
           Eigen::VectorXd* dL_dtheta, const std::vector<int>& which = {}) const override;

  // Float kernels in the batched values, gradients and Hessian products (the default, as
  // NeuralSdf); gradient checks switch to double. vjp's dL_dtheta is always computed in double.
  void set_float_kernels(bool on);
  Eigen::VectorXd code() const { return param_values(); }
  const DeepSdfFamily& family() const { return *family_; }
  double bound() const { return bound_; }

 private:
  // The decoded network at the current code (double kernels: the adjoint's checks need them).
  std::shared_ptr<const NeuralSdf> decoded() const;

  std::shared_ptr<const DeepSdfFamily> family_;
  std::string file_;
  double bound_;
  mutable std::mutex mutex_;
  mutable Eigen::VectorXd cached_code_;
  mutable std::shared_ptr<const NeuralSdf> cached_;
  bool float_kernels_ = true;
};

// The deepsdf nodes of a surface tree (root included), depth first.
std::vector<DeepSdfShape*> deep_sdf_nodes(Sdf& root);

template <class T>
T DeepSdfShape::f(const Vec3<T>& p, int seed) const {
  // W_z z in T (the seeded entry of z carries its derivative), added to the first layer.
  const Eigen::MatrixXd& Wz = family_->Wz;
  std::vector<T> extra(static_cast<std::size_t>(Wz.rows()), cst<T>(0.0));
  for (Eigen::Index k = 0; k < Wz.cols(); ++k) {
    const T zk = param<T>(static_cast<int>(k), seed);
    for (Eigen::Index j = 0; j < Wz.rows(); ++j) extra[static_cast<std::size_t>(j)] += cst<T>(Wz(j, k)) * zk;
  }
  return siren_value<T>(family_->net, p, &extra);
}

}  // namespace surfsup::sdf
