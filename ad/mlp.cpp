#include "ad/mlp.h"

#include <algorithm>
#include <utility>

#include <fmt/format.h>

#include "ad/kernels.h"
#include "ad/linear.h"
#include "ad/relu.h"
#include "core/error.h"

namespace surfsup::ad {
namespace {

// The view of one slice of a gradient buffer, or null when there is none.
template <class T>
OptMatRef<T> grad_view(ParamBuffer<T>* dL_dparams, Index slice) {
  if (!dL_dparams) return nullptr;
  return dL_dparams->view(slice);
}

}  // namespace

MlpConfig MlpConfig::make(Index in_dim, Index width, Index out_dim, bool layer_norm,
                          int num_hidden) {
  return MlpConfig{in_dim, std::vector<Index>(static_cast<std::size_t>(std::max(num_hidden, 0)), width),
                   out_dim, layer_norm};
}

template <class T>
Mlp<T>::Mlp(ParamBuffer<T>& params, std::string_view name, MlpConfig config)
    : config_(std::move(config)), name_(name) {
  if (config_.in_dim <= 0 || config_.out_dim <= 0) {
    fail("Mlp '{}': in_dim {} and out_dim {} must be positive", name_, config_.in_dim, config_.out_dim);
  }
  if (config_.hidden.empty()) fail("Mlp '{}': needs at least one hidden layer", name_);
  for (const Index w : config_.hidden) {
    if (w <= 0) fail("Mlp '{}': hidden width {} must be positive", name_, w);
  }
  Index fan_in = config_.in_dim;
  for (std::size_t k = 0; k <= config_.hidden.size(); ++k) {
    const Index fan_out = k < config_.hidden.size() ? config_.hidden[k] : config_.out_dim;
    weights_.push_back(params.add(fmt::format("{}/linear_{}/w", name_, k), fan_in, fan_out));
    biases_.push_back(params.add(fmt::format("{}/linear_{}/b", name_, k), 1, fan_out));
    fan_in = fan_out;
  }
  if (config_.layer_norm) {
    norm_gain_ = params.add(fmt::format("{}/layer_norm/gain", name_), 1, config_.out_dim);
    norm_bias_ = params.add(fmt::format("{}/layer_norm/bias", name_), 1, config_.out_dim);
  }
}

template <class T>
void Mlp<T>::init(ParamBuffer<T>& params, std::mt19937_64& rng) const {
  for (Index k = 0; k < num_layers(); ++k) {
    if (k + 1 < num_layers()) {
      params.he_uniform(weights_[static_cast<std::size_t>(k)], rng);
    } else {
      params.glorot_uniform(weights_[static_cast<std::size_t>(k)], rng);
    }
    params.fill(biases_[static_cast<std::size_t>(k)], T(0));
  }
  if (config_.layer_norm) {
    params.fill(norm_gain_, T(1));
    params.fill(norm_bias_, T(0));
  }
}

template <class T>
void Mlp<T>::prepare(MlpWorkspace<T>& ws, Index n) const {
  ws.hidden.resize(config_.hidden.size());
  for (std::size_t k = 0; k < config_.hidden.size(); ++k) ws.hidden[k].resize(n, config_.hidden[k]);
  if (config_.layer_norm) ws.out_pre_norm.resize(n, config_.out_dim);
}

template <class T>
void Mlp<T>::forward(const ParamBuffer<T>& params, ConstMatRef<T> x, MlpWorkspace<T>& ws,
                     MatRef<T> y) const {
  detail::check_shape(name_, "x", x, x.rows(), config_.in_dim);
  prepare(ws, x.rows());
  linear_forward<T>(x, params.view(weights_[0]), params.view(biases_[0]), ws.hidden[0]);
  forward_tail(params, ws, y);
}

template <class T>
void Mlp<T>::forward_tail(const ParamBuffer<T>& params, MlpWorkspace<T>& ws, MatRef<T> y) const {
  const std::size_t n_hidden = config_.hidden.size();
  if (ws.hidden.size() != n_hidden) fail("Mlp '{}': workspace not prepared", name_);
  const Index n = ws.hidden[0].rows();
  detail::check_shape(name_, "z_0", ws.hidden[0], n, config_.hidden[0]);
  detail::check_shape(name_, "y", y, n, config_.out_dim);
  relu_forward<T>(ws.hidden[0], ws.hidden[0]);
  for (std::size_t k = 1; k < n_hidden; ++k) {
    linear_forward<T>(ws.hidden[k - 1], params.view(weights_[k]), params.view(biases_[k]), ws.hidden[k]);
    relu_forward<T>(ws.hidden[k], ws.hidden[k]);
  }
  const Index w_out = weights_[n_hidden];
  const Index b_out = biases_[n_hidden];
  if (config_.layer_norm) {
    linear_forward<T>(ws.hidden[n_hidden - 1], params.view(w_out), params.view(b_out), ws.out_pre_norm);
    layer_norm_forward<T>(ws.out_pre_norm, params.view(norm_gain_), params.view(norm_bias_), y, ws.norm);
  } else {
    linear_forward<T>(ws.hidden[n_hidden - 1], params.view(w_out), params.view(b_out), y);
  }
}

template <class T>
const RowBuffer<T>& Mlp<T>::vjp_tail(const ParamBuffer<T>& params, MlpWorkspace<T>& ws,
                               ConstMatRef<T> dL_dy, ParamBuffer<T>* dL_dparams) const {
  const std::size_t n_hidden = config_.hidden.size();
  if (ws.hidden.size() != n_hidden) fail("Mlp '{}': workspace holds no forward pass", name_);
  const Index n = ws.hidden[0].rows();
  detail::check_shape(name_, "dL_dy", dL_dy, n, config_.out_dim);
  if (dL_dparams && (dL_dparams->size() != params.size() || dL_dparams->num_slices() != params.num_slices())) {
    fail("Mlp '{}': gradient buffer layout differs from the parameters'", name_);
  }
  const auto grad = [&](Index slice) { return grad_view(dL_dparams, slice); };

  ws.d_hidden.resize(n_hidden);
  for (std::size_t k = 0; k < n_hidden; ++k) ws.d_hidden[k].resize(n, config_.hidden[k]);
  if (config_.layer_norm) {
    ws.d_out_pre_norm.resize(n, config_.out_dim);
    detail::set_zero<T>(ws.d_out_pre_norm);
    layer_norm_vjp<T>(ws.out_pre_norm, params.view(norm_gain_), ws.norm, dL_dy, ws.d_out_pre_norm,
                      grad(norm_gain_), grad(norm_bias_));
  }
  // Layer k maps hidden[k - 1] to the pre-activation whose gradient is dL/dz_k (the output layer's
  // is dL/dz; hidden layer k's is d_hidden[k]).
  for (std::size_t k = n_hidden; k >= 1; --k) {
    const ConstMatRef<T> dL_dz = k < n_hidden ? ConstMatRef<T>(ws.d_hidden[k])
                                 : config_.layer_norm ? ConstMatRef<T>(ws.d_out_pre_norm)
                                                      : dL_dy;
    RowBuffer<T>& d_in = ws.d_hidden[k - 1];
    detail::set_zero<T>(d_in);
    linear_vjp<T>(ws.hidden[k - 1], params.view(weights_[k]), dL_dz, d_in, grad(weights_[k]),
                  grad(biases_[k]));
    relu_vjp_in_place<T>(ws.hidden[k - 1], d_in);
  }
  return ws.d_hidden[0];
}

template <class T>
void Mlp<T>::vjp(const ParamBuffer<T>& params, ConstMatRef<T> x, MlpWorkspace<T>& ws,
                 ConstMatRef<T> dL_dy, OptMatRef<T> dL_dx, ParamBuffer<T>* dL_dparams) const {
  detail::check_shape(name_, "x", x, x.rows(), config_.in_dim);
  if (ws.hidden.empty() || ws.hidden[0].rows() != x.rows()) {
    fail("Mlp '{}': workspace holds no forward pass for these {} rows", name_, x.rows());
  }
  const RowBuffer<T>& dL_dz0 = vjp_tail(params, ws, dL_dy, dL_dparams);
  if (!dL_dx && !dL_dparams) return;
  linear_vjp<T>(x, params.view(weights_[0]), dL_dz0, dL_dx, grad_view(dL_dparams, weights_[0]),
                grad_view(dL_dparams, biases_[0]));
}

template class Mlp<float>;
template class Mlp<double>;

}  // namespace surfsup::ad
