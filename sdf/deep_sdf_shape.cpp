#include "sdf/deep_sdf_shape.h"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "core/error.h"

namespace surfsup::sdf {

DeepSdfShape::DeepSdfShape(std::shared_ptr<const DeepSdfFamily> family, std::string file, const Eigen::VectorXd& code,
                           double bound)
    : family_(std::move(family)), file_(std::move(file)), bound_(bound) {
  if (!family_) fail("deepsdf: no family");
  family_->check();
  if (code.size() != family_->code_dim())
    fail("deepsdf: a code of {} entries, the family {} has {}", code.size(), family_->family, family_->code_dim());
  if (!(bound_ > 0) || !std::isfinite(bound_)) fail("deepsdf: bound = {} must be positive", bound_);
  for (Eigen::Index k = 0; k < code.size(); ++k) {
    if (!(std::abs(code[k]) <= bound_))
      fail("deepsdf: code entry z{} = {} is outside [-{}, {}] (the bound)", k, code[k], bound_, bound_);
    add_param(fmt::format("z{}", k), code[k], -bound_, bound_);
  }
}

void DeepSdfShape::set_float_kernels(bool on) {
  const std::lock_guard<std::mutex> lock(mutex_);
  float_kernels_ = on;
  cached_.reset();
}

std::shared_ptr<const NeuralSdf> DeepSdfShape::decoded() const {
  const Eigen::VectorXd z = param_values();
  const std::lock_guard<std::mutex> lock(mutex_);
  if (!cached_ || cached_code_.size() != z.size() || cached_code_ != z) {
    auto n = std::make_shared<NeuralSdf>(family_->decode(z));
    n->set_float_kernels(float_kernels_);
    cached_ = std::move(n);
    cached_code_ = z;
  }
  return cached_;
}

toml::table DeepSdfShape::to_toml() const {
  if (file_.empty()) fail("deepsdf: the family has no file; its TOML form refers to the file");
  toml::table t;
  t.insert("type", "deepsdf");
  if (!name().empty()) t.insert("name", name());
  t.insert("family", file_);
  toml::array code;
  for (const double v : param_values()) code.push_back(v);
  t.insert("code", code);
  t.insert("bound", bound_);
  return t;
}

Aabb DeepSdfShape::bounds() const {
  const SirenNetwork& n = family_->net;
  return {n.centre.array() - n.scale, n.centre.array() + n.scale};
}

void DeepSdfShape::values(const Points& p, Eigen::VectorXd& F) const { decoded()->values(p, F); }

void DeepSdfShape::values_and_gradients(const Points& p, Eigen::VectorXd& F, Points& grad) const {
  decoded()->values_and_gradients(p, F, grad);
}

void DeepSdfShape::hessian_times(const Points& p, const Points& u, Points& Hu) const { decoded()->hessian_times(p, u, Hu); }

void DeepSdfShape::vjp(const Points& p, const Eigen::VectorXd& dL_dF, const Points& dL_dgrad, Points* dL_dp,
                       Eigen::VectorXd* dL_dtheta, const std::vector<int>& which) const {
  const Eigen::Index n = p.rows();
  if (dL_dF.size() != n || dL_dgrad.rows() != n)
    fail("deepsdf vjp: {} points, {} dL_dF and {} dL_dgrad rows", n, dL_dF.size(), dL_dgrad.rows());
  const int D = family_->code_dim();
  for (const int k : which)
    if (k < 0 || k >= D) fail("deepsdf vjp: parameter index {} out of range (the code has {} entries)", k, D);
  const Eigen::Index K = which.empty() ? D : static_cast<Eigen::Index>(which.size());
  if (dL_dtheta && dL_dtheta->size() != K) fail("deepsdf vjp: dL_dtheta has {} entries, expected {}", dL_dtheta->size(), K);
  if (dL_dp) {
    if (dL_dp->rows() != n) fail("deepsdf vjp: dL_dp has {} rows, expected {}", dL_dp->rows(), n);
    decoded()->vjp(p, dL_dF, dL_dgrad, dL_dp, nullptr, {});
  }
  if (!dL_dtheta || n == 0) return;

  // One reverse pass over the forward-mode tangent, in blocks of points; block sums added in order.
  const SirenNetwork& net = family_->net;
  const Eigen::VectorXd z = param_values();
  const Eigen::VectorXd b0 = net.b[0] + family_->Wz * z;
  constexpr Eigen::Index kBlock = 256;
  const Eigen::Index blocks = (n + kBlock - 1) / kBlock;
  const int L = net.depth();
  const bool tangent = !is_zero(dL_dgrad);  // without dL_dgrad, F's reverse pass alone
  std::vector<Eigen::VectorXd> partial(static_cast<std::size_t>(blocks));
#pragma omp parallel for schedule(dynamic)
  for (Eigen::Index blk = 0; blk < blocks; ++blk) {
    const Eigen::Index i0 = blk * kBlock, m = std::min(kBlock, n - i0);
    Eigen::MatrixXd X(3, m), U(3, m);
    Eigen::RowVectorXd w(m);
    for (Eigen::Index c = 0; c < m; ++c) {
      for (int k = 0; k < 3; ++k) {
        const double lo = net.centre[k] - net.scale, hi = net.centre[k] + net.scale, v = p(i0 + c, k);
        const bool inside = v >= lo && v <= hi;  // a clamped axis: F(q(p)) does not move with it
        X(k, c) = (std::clamp(v, lo, hi) - net.centre[k]) / net.scale;
        U(k, c) = inside ? dL_dgrad(i0 + c, k) : 0.0;
      }
      w[c] = dL_dF[i0 + c] * net.scale;
    }
    std::vector<Eigen::MatrixXd> H(static_cast<std::size_t>(L)), C(static_cast<std::size_t>(L)), Ad(static_cast<std::size_t>(L));
    Eigen::MatrixXd h = X, hd = U;  // the layer's input and its tangent
    for (int l = 0; l < L; ++l) {
      const auto ul = static_cast<std::size_t>(l);
      const double omega = l == 0 ? net.first_omega : net.hidden_omega;
      const Eigen::VectorXd& b = l == 0 ? b0 : net.b[ul];
      const Eigen::MatrixXd A = (net.W[ul] * h).colwise() + b;
      H[ul] = (omega * A).array().sin().matrix();
      C[ul] = (omega * A).array().cos().matrix();
      h = H[ul];
      if (!tangent) continue;
      Ad[ul] = net.W[ul] * hd;
      hd = (omega * C[ul].array() * Ad[ul].array()).matrix();
    }
    const Eigen::VectorXd wo = net.W.back().row(0).transpose();
    Eigen::MatrixXd GH = wo * w;                                      // dJ/dh_L: w_i scale Wo^T
    Eigen::MatrixXd GHd = wo * Eigen::RowVectorXd::Ones(m);           // dJ/dh'_L: Wo^T
    Eigen::MatrixXd GA;
    for (int l = L - 1; l >= 0; --l) {
      const auto ul = static_cast<std::size_t>(l);
      const double omega = l == 0 ? net.first_omega : net.hidden_omega;
      // h = sin(omega a), h' = omega cos(omega a) a'
      if (!tangent) {
        GA = (omega * GH.array() * C[ul].array()).matrix();
        if (l > 0) GH = net.W[ul].transpose() * GA;
        continue;
      }
      GA = (omega * GH.array() * C[ul].array() - omega * omega * GHd.array() * H[ul].array() * Ad[ul].array()).matrix();
      const Eigen::MatrixXd GAd = (omega * GHd.array() * C[ul].array()).matrix();
      if (l > 0) {
        GH = net.W[ul].transpose() * GA;
        GHd = net.W[ul].transpose() * GAd;
      }
    }
    partial[static_cast<std::size_t>(blk)] = GA.rowwise().sum();  // dJ / d(first bias)
  }
  Eigen::VectorXd g_bias = Eigen::VectorXd::Zero(net.width());
  for (const Eigen::VectorXd& g : partial) g_bias += g;
  const Eigen::VectorXd dz = family_->Wz.transpose() * g_bias;
  for (Eigen::Index k = 0; k < K; ++k) (*dL_dtheta)[k] += dz[which.empty() ? k : which[static_cast<std::size_t>(k)]];
}

SURFSUP_SDF_INSTANTIATE(DeepSdfShape);

namespace {
void collect_deep_sdf_nodes(Sdf& s, std::vector<DeepSdfShape*>& found) {
  if (auto* d = dynamic_cast<DeepSdfShape*>(&s)) found.push_back(d);
  for (const SdfPtr& c : s.children()) collect_deep_sdf_nodes(*c, found);
}
}  // namespace

std::vector<DeepSdfShape*> deep_sdf_nodes(Sdf& root) {
  std::vector<DeepSdfShape*> found;
  collect_deep_sdf_nodes(root, found);
  return found;
}

}  // namespace surfsup::sdf
