#pragma once
// mlp: a multilayer perceptron made of the linear, relu and layer_norm ops.
//   h_0 = relu(x W_0 + b_0), h_k = relu(h_{k-1} W_k + b_k), z = h_last W_out + b_out,
//   y = layer_norm(z) (gain, bias) if config.layer_norm, else y = z.
// x: n x in_dim, y: n x out_dim. Parameters are slices of a ParamBuffer, so every MLP of a network
// shares one buffer; the slices are named "<name>/linear_<k>/w" (in_k x out_k), ".../b" (1 x out_k)
// for k = 0 .. hidden.size() (the last is the output layer), and "<name>/layer_norm/gain",
// "<name>/layer_norm/bias" (1 x out_dim).
//
// The forward keeps what the VJP needs in an MlpWorkspace, which the caller owns and reuses: its
// buffers (ad::RowBuffer) reallocate only when the row count grows past their capacity. The VJP
// reads the forward's x again.
//
// forward_tail / vjp_tail expose the network after its first linear layer, for callers that
// compute z_0 = x W_0 + b_0 themselves (the GNS edge MLP splits W_0 over [edge, receiver, sender]
// and gathers the node products, DESIGN.md "model/"): write z_0 into workspace.hidden[0], run
// forward_tail; vjp_tail leaves dL/dz_0 in workspace.d_hidden[0].
#include <random>
#include <string>
#include <string_view>
#include <vector>

#include "ad/layer_norm.h"
#include "ad/params.h"
#include "ad/row_buffer.h"
#include "ad/types.h"

namespace surfsup::ad {

struct MlpConfig {
  Index in_dim = 0;
  std::vector<Index> hidden;  // widths of the hidden layers; at least one
  Index out_dim = 0;
  bool layer_norm = true;     // LayerNorm on the output

  // The GNS default: num_hidden hidden layers of width `width`.
  static MlpConfig make(Index in_dim, Index width, Index out_dim, bool layer_norm = true,
                        int num_hidden = 2);
};

template <class T>
struct MlpWorkspace {
  // RowBuffers keep their capacity, so a run over row counts that change (graphs' edges) stops
  // allocating at its largest.
  std::vector<RowBuffer<T>> hidden;    // hidden[k]: h_k, post-ReLU (n x hidden[k]); ReLU in place
  RowBuffer<T> out_pre_norm;           // z (n x out_dim), kept only with layer_norm
  LayerNormSaved<T> norm;
  std::vector<RowBuffer<T>> d_hidden;  // VJP scratch: dL/d(pre-activation of hidden layer k)
  RowBuffer<T> d_out_pre_norm;         // VJP scratch: dL/dz, only with layer_norm
};

template <class T>
class Mlp {
 public:
  // Adds this MLP's slices (all zero) to params; see init(). Throws Error on a bad config.
  Mlp(ParamBuffer<T>& params, std::string_view name, MlpConfig config);

  const MlpConfig& config() const { return config_; }
  const std::string& name() const { return name_; }
  Index num_layers() const { return static_cast<Index>(weights_.size()); }  // hidden + output
  Index weight_slice(Index layer) const { return weights_.at(static_cast<std::size_t>(layer)); }
  Index bias_slice(Index layer) const { return biases_.at(static_cast<std::size_t>(layer)); }
  Index norm_gain_slice() const { return norm_gain_; }  // -1 without layer_norm
  Index norm_bias_slice() const { return norm_bias_; }  // -1 without layer_norm

  // He-uniform weights for layers feeding a ReLU, Glorot-uniform for the output layer, zero
  // biases, LayerNorm gain 1 and bias 0.
  void init(ParamBuffer<T>& params, std::mt19937_64& rng) const;

  // Sizes the workspace for n rows (no reallocation if already sized).
  void prepare(MlpWorkspace<T>& ws, Index n) const;

  // Overwrites y (n x out_dim) and the workspace. y must not alias x.
  void forward(const ParamBuffer<T>& params, ConstMatRef<T> x, MlpWorkspace<T>& ws,
               MatRef<T> y) const;
  // As forward, from z_0 = ws.hidden[0] (n x hidden[0], after prepare(ws, n)).
  void forward_tail(const ParamBuffer<T>& params, MlpWorkspace<T>& ws, MatRef<T> y) const;

  // Given the forward's x and workspace: adds dL/dx into dL_dx (n x in_dim; null: skipped) and
  // dL/dparams into this MLP's slices of dL_dparams (same layout as params; null: skipped, and so
  // are the weight-gradient products). Overwrites the workspace's VJP scratch.
  void vjp(const ParamBuffer<T>& params, ConstMatRef<T> x, MlpWorkspace<T>& ws,
           ConstMatRef<T> dL_dy, OptMatRef<T> dL_dx, ParamBuffer<T>* dL_dparams) const;
  // As vjp, stopping at z_0: overwrites ws.d_hidden[0] with dL/dz_0 and returns it; adds the
  // gradients of every parameter but W_0 and b_0.
  const RowBuffer<T>& vjp_tail(const ParamBuffer<T>& params, MlpWorkspace<T>& ws, ConstMatRef<T> dL_dy,
                         ParamBuffer<T>* dL_dparams) const;

 private:
  MlpConfig config_;
  std::string name_;
  std::vector<Index> weights_;
  std::vector<Index> biases_;
  Index norm_gain_ = -1;
  Index norm_bias_ = -1;
};

extern template class Mlp<float>;
extern template class Mlp<double>;

}  // namespace surfsup::ad
