#include "model/gnn.h"

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <type_traits>
#include <utility>

#include <fmt/format.h>

#include "ad/layer_norm.h"
#include "ad/linear.h"
#include "ad/scatter_add.h"
#include "model/envelope.h"
#include "core/error.h"

namespace surfsup::model {
namespace {

using ad::ConstMatRef;
using ad::Index;
using ad::Mat;
using ad::MatRef;
using ad::OptMatRef;

// Row loops run on OpenMP threads only when they touch this many scalars.
constexpr Index kParallelMinWork = Index{1} << 15;
// Weight gradients of an edge MLP are summed per chunk of tiles, a fixed number of chunks for any
// thread count (deterministic), then the chunks in order.
constexpr std::size_t kGradChunks = 16;

template <class F>
void for_rows(Index n, Index cols, F&& f) {
#pragma omp parallel for schedule(static) if (n * cols >= kParallelMinWork)
  for (Index i = 0; i < n; ++i) f(i);
}

template <class T>
void zero(ad::RowBuffer<T>& m, Index rows, Index cols) {
  m.resize(rows, cols);
  for_rows(rows, cols, [&](Index i) { m.row(i).setZero(); });
}

// out = a + b, row-parallel; out may be a (in place).
template <class T>
void add(ConstMatRef<T> a, ConstMatRef<T> b, MatRef<T> out) {
  for_rows(out.rows(), out.cols(), [&](Index i) { out.row(i) = a.row(i) + b.row(i); });
}

// Grows v to at least n elements (never shrinks, so buffers survive a switch of ForwardMode).
template <class V>
void ensure_size(V& v, std::size_t n) {
  if (v.size() < n) v.resize(n);
}

// Runs f with the VJP buffers of `scratch` lent to `ws`: the ad::Mlp calls of one row count share
// one set of them instead of each holding its own.
template <class T, class F>
void with_scratch(ad::MlpWorkspace<T>& scratch, ad::MlpWorkspace<T>& ws, F&& f) {
  const auto lend = [&] {
    std::swap(scratch.d_hidden, ws.d_hidden);
    std::swap(scratch.d_out_pre_norm, ws.d_out_pre_norm);
  };
  lend();
  f();
  lend();
}

// Rows [row0, row0 + rows) of a gradient slice, or null without a gradient buffer.
template <class T>
OptMatRef<T> grad_rows(ad::ParamBuffer<T>* dL_dparams, Index slice, Index row0, Index rows) {
  if (!dL_dparams) return nullptr;
  return dL_dparams->view(slice).middleRows(row0, rows);
}

template <class T>
std::size_t mat_bytes(const Mat<T>& m) {
  return static_cast<std::size_t>(m.size()) * sizeof(T);
}
template <class T>
std::size_t mat_bytes(const ad::RowBuffer<T>& m) {
  return m.capacity_bytes();
}
template <class T>
std::size_t vec_bytes(const std::vector<T>& v) {
  return v.capacity() * sizeof(T);
}

template <class T>
std::size_t mlp_bytes(const ad::MlpWorkspace<T>& ws) {
  std::size_t b = mat_bytes(ws.out_pre_norm) + mat_bytes(ws.d_out_pre_norm) + vec_bytes(ws.norm.mean) +
                  vec_bytes(ws.norm.rstd);
  for (const ad::RowBuffer<T>& m : ws.hidden) b += mat_bytes(m);
  for (const ad::RowBuffer<T>& m : ws.d_hidden) b += mat_bytes(m);
  return b;
}

// Tiles of whole receivers, each with about target_rows edges (a receiver with more edges gets a
// tile of its own), covering every node, into tiles (overwritten, capacity kept). Needs
// receiver-sorted edges.
void make_tiles(const ad::RowIndex& receivers, Index target_rows, std::vector<detail::EdgeTile>& tiles) {
  const std::span<const std::int32_t> offsets = receivers.offsets();
  tiles.clear();
  Index node = 0;
  while (node < receivers.n_rows()) {
    detail::EdgeTile t;
    t.node_begin = node;
    t.edge_begin = offsets[static_cast<std::size_t>(node)];
    do {
      ++node;
    } while (node < receivers.n_rows() && offsets[static_cast<std::size_t>(node)] - t.edge_begin < target_rows);
    t.node_end = node;
    t.edge_end = offsets[static_cast<std::size_t>(node)];
    tiles.push_back(t);
  }
}

// The edges of tile t that land on receiver i, as rows of the tile's buffers: [first, last).
std::pair<Index, Index> receiver_rows(const ad::RowIndex& receivers, const detail::EdgeTile& t, Index i) {
  const std::span<const std::int32_t> offsets = receivers.offsets();
  return {offsets[static_cast<std::size_t>(i)] - t.edge_begin, offsets[static_cast<std::size_t>(i) + 1] - t.edge_begin};
}

// y = broadcast b; y += x W (one tile, in cache).
template <class X, class W, class B, class Y>
void affine(const X& x, const W& w, const B& b, Y&& y) {
  for (Index r = 0; r < y.rows(); ++r) y.row(r) = b.row(0);
  y.noalias() += x * w;
}

template <class Y>
void relu_in_place(Y&& y) {
  using T = typename std::decay_t<Y>::Scalar;
  for (Index r = 0; r < y.rows(); ++r) y.row(r) = y.row(r).cwiseMax(T(0));
}

// One set of tile buffers per OpenMP thread (the count may change between calls).
template <class T>
void prepare_tile_scratch(std::vector<detail::EdgeTileScratch<T>>& scratch, Index rows, Index L, std::size_t H) {
  ensure_size(scratch, static_cast<std::size_t>(omp_get_max_threads()));
  for (detail::EdgeTileScratch<T>& s : scratch) {
    s.hidden.resize(H);
    for (ad::RowBuffer<T>& h : s.hidden) h.resize(rows, L);
    for (ad::RowBuffer<T>* b : {&s.pre_norm, &s.out, &s.d, &s.d_prev}) b->resize(rows, L);
  }
}

const GnnConfig& validated(const GnnConfig& config) {
  config.validate();
  return config;
}

}  // namespace

std::string_view to_string(ForwardMode mode) {
  switch (mode) {
    case ForwardMode::kInference: return "inference";
    case ForwardMode::kTraining: return "training";
  }
  fail("to_string: ForwardMode value {} out of range", static_cast<int>(mode));
}

std::string_view to_string(ContactStep step) {
  switch (step) {
    case ContactStep::kFree: return "free";
    case ContactStep::kInelastic: return "inelastic";
    case ContactStep::kPassive: return "passive";
  }
  fail("to_string: ContactStep value {} out of range", static_cast<int>(step));
}

ContactStep parse_contact_step(std::string_view name) {
  for (const ContactStep s : {ContactStep::kFree, ContactStep::kInelastic, ContactStep::kPassive})
    if (name == to_string(s)) return s;
  fail("contact step '{}' is not one of free, inelastic, passive", name);
}

GnnConfig GnnConfig::small(Index node_in) { return GnnConfig{64, 5, 2, node_in, kEdgeFeatureDim, 3}; }
GnnConfig GnnConfig::paper(Index node_in) { return GnnConfig{128, 10, 2, node_in, kEdgeFeatureDim, 3}; }

void GnnConfig::validate() const {
  if (latent <= 0) fail("GnnConfig: latent {} must be positive", latent);
  if (message_passing < 1) fail("GnnConfig: message_passing {} must be at least 1", message_passing);
  if (mlp_hidden_layers < 1) fail("GnnConfig: mlp_hidden_layers {} must be at least 1", mlp_hidden_layers);
  if (node_in <= 0) fail("GnnConfig: node_in {} must be positive", node_in);
  if (edge_in <= 0) fail("GnnConfig: edge_in {} must be positive", edge_in);
  if (out_dim <= 0) fail("GnnConfig: out_dim {} must be positive", out_dim);
  if (edge_envelope && edge_in <= kEdgeNormColumn)
    fail("GnnConfig: edge_envelope reads |d| from edge feature column {}, but edge_in is {}", kEdgeNormColumn, edge_in);
  if (gate_column >= node_in) fail("GnnConfig: gate_column {} is not a node feature column (node_in {})", gate_column, node_in);
  if (!pairwise_decoder && (gate_column >= 0 || out_offset != std::array<double, 3>{0.0, 0.0, 0.0}))
    fail("GnnConfig: gate_column and out_offset belong to the pairwise decoder, which is off");
  if (pairwise_decoder && out_dim != 3) fail("GnnConfig: the pairwise decoder's offset has 3 entries, out_dim is {}", out_dim);
  if (contact_column >= 0) {
    if (!pairwise_decoder) fail("GnnConfig: contact_column belongs to the pairwise decoder, which is off");
    if (gate_column >= 0) fail("GnnConfig: contact_column and gate_column are two gates for one term; set one");
    if (contact_column + 6 > node_in)
      fail("GnnConfig: contact_column {} needs 6 node feature columns, node_in is {}", contact_column, node_in);
  }
  if (contact_column >= 0 || contact_slots > 0)
    for (const double v : out_scale)
      if (!(v > 0) || !std::isfinite(v)) fail("GnnConfig: out_scale entries must be positive and finite");
  if (contact_slots < 0) fail("GnnConfig: contact_slots {} must not be negative", contact_slots);
  if (contact_slots == 0 && contact_slot_column >= 0)
    fail("GnnConfig: contact_slot_column {} is set without contact slots", contact_slot_column);
  if (contact_slots > 0) {
    if (!pairwise_decoder) fail("GnnConfig: contact_slots belong to the pairwise decoder, which is off");
    if (gate_column >= 0 || contact_column >= 0)
      fail("GnnConfig: the contact head replaces gate_column and contact_column; set one");
    if (contact_slot_column < 1 || contact_slot_column + kContactSlotWidth * contact_slots != node_in)
      fail("GnnConfig: {} contact slots from column {} must be the last node feature columns (node_in {}), after at least one other",
           contact_slots, contact_slot_column, node_in);
  }
  if (contact_slots > 8) fail("GnnConfig: contact_slots {} must be at most 8", contact_slots);
  if (contact_step != ContactStep::kFree) {
    if (contact_slots == 0) fail("GnnConfig: contact_step {} needs the contact head (contact_slots > 0)", to_string(contact_step));
    if (!(contact_speed_scale > 0) || !std::isfinite(contact_speed_scale) || !(contact_softness > 0) ||
        !std::isfinite(contact_softness))
      fail("GnnConfig: contact_step {} needs a positive contact_speed_scale and contact_softness", to_string(contact_step));
    for (const double v : out_mean)
      if (!std::isfinite(v)) fail("GnnConfig: out_mean entries must be finite");
  }
  if (!(contact_restitution >= 0 && contact_restitution <= 1))
    fail("GnnConfig: contact_restitution {} must lie in [0, 1]", contact_restitution);
  if (contact_restitution != 1 && contact_step != ContactStep::kPassive)
    fail("GnnConfig: contact_restitution {} bounds the passive contact step, which is off ({})", contact_restitution,
         to_string(contact_step));
}

namespace {
// The contact head's frame inputs after the latent: t, v_n, n_z.
constexpr Index kHeadFrameInputs = 3;

// The contact gate's matrix C_i from its 6 node feature columns (xx, yy, zz, xy, xz, yz).
template <class T>
Eigen::Matrix<T, 3, 3> contact_matrix(ConstMatRef<T> node_feats, Index i, Index col) {
  const auto c = node_feats.row(i).segment(col, 6);
  Eigen::Matrix<T, 3, 3> m;
  m << c[0], c[3], c[4], c[3], c[1], c[5], c[4], c[5], c[2];
  return m;
}

// The first column of contact slot a.
Index slot_column(const GnnConfig& c, std::int32_t a) { return c.contact_slot_column + kContactSlotWidth * a; }

// sigma S^-1 as a row: the contact head's normal n (metres) to the output's normalised units.
template <class T>
Eigen::Matrix<T, 1, 3> head_direction_scale(const GnnConfig& c) {
  const Eigen::Vector3d S = Eigen::Map<const Eigen::Vector3d>(c.out_scale.data());
  return (S.mean() * S.cwiseInverse()).transpose().cast<T>();
}

// GnnConfig::contact_step: rho(x) and rho'(x) with softness delta.
template <class T>
T soft_ramp(T x, T delta) {
  return x <= T(0) ? T(0) : x < delta ? x * x / (2 * delta) : x - delta / 2;
}
template <class T>
T soft_ramp_slope(T x, T delta) {
  return x <= T(0) ? T(0) : x < delta ? x / delta : T(1);
}

// One contact's push p (metres per frame^2, along n) under GnnConfig::contact_step, and its
// partial derivatives in the head's scalar h, the nearness t, the approach w = v . n and the
// normal velocity u = w + y_(a-1) . n it would leave with (w also enters through u).
template <class T>
struct ContactPush {
  T p, dp_dh, dp_dt, dp_dw, dp_du;
};
template <class T>
ContactPush<T> contact_push(ContactStep step, T t, T h, T w, T u, T sigma, T delta, T restitution) {
  if (step == ContactStep::kInelastic) {
    const T sig = T(1) / (T(1) + std::exp(-h)), r = soft_ramp(-u, delta);
    return {t * sig * r, t * r * sig * (T(1) - sig), sig * r, T(0), -t * sig * soft_ramp_slope(-u, delta)};
  }
  // kPassive: p = q - rho(q - hi) + rho(lo - q), q = t h sigma, hi = rho(a - u) + delta,
  // lo = -rho(a + u) - delta, a = e (rho(w) + rho(-w)).
  const T q = t * h * sigma;
  const T a = restitution * (soft_ramp(w, delta) + soft_ramp(-w, delta));
  const T hi = soft_ramp(a - u, delta) + delta, lo = -soft_ramp(a + u, delta) - delta;
  const T dp_dhi = soft_ramp_slope(q - hi, delta), dp_dlo = soft_ramp_slope(lo - q, delta);
  const T dp_dq = T(1) - dp_dhi - dp_dlo;
  const T s_hi = soft_ramp_slope(a - u, delta), s_lo = soft_ramp_slope(a + u, delta);
  const T dp_da = dp_dhi * s_hi - dp_dlo * s_lo;
  return {q - soft_ramp(q - hi, delta) + soft_ramp(lo - q, delta), dp_dq * t * sigma, dp_dq * h * sigma,
          dp_da * restitution * (soft_ramp_slope(w, delta) - soft_ramp_slope(-w, delta)), -dp_dhi * s_hi - dp_dlo * s_lo};
}

// One node's contact step, contacts [k0, k1) of the workspace's list: y (m / frame^2) enters as
// y_0 and leaves as y_last; with `saved`, each contact's y_(a-1) and push kept for backward.
template <class T>
struct ContactSaved {
  Eigen::Matrix<T, 3, 1> y_prev[8];
  ContactPush<T> push[8];
};
template <class T>
void apply_contacts(const GnnConfig& c, ConstMatRef<T> node_feats, const GnnWorkspace<T>& ws, std::size_t k0, std::size_t k1,
                    Eigen::Matrix<T, 3, 1>& y, ContactSaved<T>* saved) {
  const T speed = static_cast<T>(c.contact_speed_scale), delta = static_cast<T>(c.contact_softness);
  const T sigma = static_cast<T>(Eigen::Map<const Eigen::Vector3d>(c.out_scale.data()).mean());
  for (std::size_t k = k0; k < k1; ++k) {
    const auto slot = node_feats.row(ws.contact_node[k]).segment(slot_column(c, ws.contact_slot[k]), kContactSlotWidth);
    const Eigen::Matrix<T, 3, 1> n(slot[1], slot[2], slot[3]);
    const T w = slot[4] * speed;
    const ContactPush<T> push =
        contact_push(c.contact_step, slot[0], ws.node_out(static_cast<Index>(k), 0), w, w + y.dot(n), sigma, delta,
                     static_cast<T>(c.contact_restitution));
    if (saved) {
      saved->y_prev[k - k0] = y;
      saved->push[k - k0] = push;
    }
    y += push.p * n;
  }
}

// The contacts (node, slot) with t > 0 in node order, and the head's input rows [v_i, t, v_n, n_z].
template <class T>
void gather_contacts(const GnnConfig& c, ConstMatRef<T> node_feats, const ad::RowBuffer<T>& v, GnnWorkspace<T>& ws) {
  const Index L = c.latent;
  ws.contact_node.clear();
  ws.contact_slot.clear();
  for (Index i = 0; i < node_feats.rows(); ++i) {
    for (std::int32_t a = 0; a < c.contact_slots; ++a) {
      if (node_feats(i, slot_column(c, a)) > T(0)) {
        ws.contact_node.push_back(static_cast<std::int32_t>(i));
        ws.contact_slot.push_back(a);
      }
    }
  }
  ws.head_in.resize(static_cast<Index>(ws.contact_node.size()), L + kHeadFrameInputs);
  for (std::size_t k = 0; k < ws.contact_node.size(); ++k) {
    const Index i = ws.contact_node[k], row = static_cast<Index>(k);
    const auto slot = node_feats.row(i).segment(slot_column(c, ws.contact_slot[k]), kContactSlotWidth);
    ws.head_in.row(row).head(L) = v.row(i);
    ws.head_in(row, L) = slot[0];
    ws.head_in(row, L + 1) = slot[4];
    ws.head_in(row, L + 2) = slot[3];
  }
}

}  // namespace

template <class T>
std::size_t GnnWorkspace<T>::bytes() const {
  std::size_t b = senders.bytes() + receivers.bytes() + tiles.capacity() * sizeof(detail::EdgeTile) +
                  (edge_weight.capacity() + d_edge_weight.capacity()) * sizeof(T);
  for (const auto* mats : {&node_latents, &edge_latents, &node_inputs}) {
    for (const ad::RowBuffer<T>& m : *mats) b += mat_bytes(m);
  }
  for (const ad::RowBuffer<T>* m : {&from_receiver, &from_sender, &node_update, &d_node, &d_edge, &d_first_layer,
                          &d_node_inputs, &d_from_receiver, &d_from_sender}) {
    b += mat_bytes(*m);
  }
  for (const ad::RowBuffer<T>* m :
       {&node_out, &pair_out, &d_node_out, &d_pair_out, &head_in, &d_head_in, &d_pair_node, &d_slot, &pre_contact})
    b += mat_bytes(*m);
  b += (contact_node.capacity() + contact_slot.capacity()) * sizeof(std::int32_t);
  for (const ad::MlpWorkspace<T>* w :
       {&node_encoder, &edge_encoder, &decoder, &pair_decoder, &edge_vjp_scratch, &node_vjp_scratch}) {
    b += mlp_bytes(*w);
  }
  for (const ad::MlpWorkspace<T>& w : node_blocks) b += mlp_bytes(w);
  for (const detail::EdgeBlockSaved<T>& s : edge_blocks) {
    b += mat_bytes(s.pre_norm) + vec_bytes(s.mean) + vec_bytes(s.rstd);
    for (const ad::RowBuffer<T>& m : s.hidden) b += mat_bytes(m);
  }
  for (const detail::EdgeTileScratch<T>& s : tile_scratch) {
    b += mat_bytes(s.pre_norm) + mat_bytes(s.out) + mat_bytes(s.d) + mat_bytes(s.d_prev);
    for (const ad::RowBuffer<T>& m : s.hidden) b += mat_bytes(m);
  }
  for (const detail::EdgeBlockGrads<T>& g : grad_chunks) {
    b += mat_bytes(g.gain) + mat_bytes(g.bias);
    for (const auto* mats : {&g.w, &g.b}) {
      for (const Mat<T>& m : *mats) b += mat_bytes(m);
    }
  }
  return b;
}

template <class T>
std::vector<typename Gnn<T>::Block> Gnn<T>::make_blocks(ad::ParamBuffer<T>& params, const GnnConfig& c) {
  std::vector<Block> blocks;
  blocks.reserve(static_cast<std::size_t>(c.message_passing));
  for (int m = 0; m < c.message_passing; ++m) {
    ad::Mlp<T> edge(params, fmt::format("processor/{}/edge", m),
                    ad::MlpConfig::make(3 * c.latent, c.latent, c.latent, true, c.mlp_hidden_layers));
    ad::Mlp<T> node(params, fmt::format("processor/{}/node", m),
                    ad::MlpConfig::make(2 * c.latent, c.latent, c.latent, true, c.mlp_hidden_layers));
    blocks.push_back(Block{std::move(edge), std::move(node)});
  }
  return blocks;
}

template <class T>
Gnn<T>::Gnn(ad::ParamBuffer<T>& params, const GnnConfig& config)
    : config_(validated(config)),
      node_encoder_(params, "node_encoder",
                    ad::MlpConfig::make(config.encoder_in(), config.latent, config.latent, true, config.mlp_hidden_layers)),
      edge_encoder_(params, "edge_encoder",
                    ad::MlpConfig::make(config.edge_in, config.latent, config.latent, true, config.mlp_hidden_layers)),
      blocks_(make_blocks(params, config)),
      decoder_(params, "decoder",
               config.contact_slots > 0
                   ? ad::MlpConfig::make(config.latent + kHeadFrameInputs, config.latent, 1, false, config.mlp_hidden_layers)
                   : ad::MlpConfig::make(config.latent, config.latent, config.out_dim, false, config.mlp_hidden_layers)) {
  if (config_.pairwise_decoder)
    pair_decoder_.emplace(params, "pair_decoder",
                          ad::MlpConfig::make(config.latent, config.latent, config.out_dim, false, config.mlp_hidden_layers));
}

template <class T>
void Gnn<T>::init(ad::ParamBuffer<T>& params, std::mt19937_64& rng) const {
  node_encoder_.init(params, rng);
  edge_encoder_.init(params, rng);
  for (const Block& b : blocks_) {
    b.edge.init(params, rng);
    b.node.init(params, rng);
  }
  decoder_.init(params, rng);
  if (pair_decoder_) pair_decoder_->init(params, rng);
}

template <class T>
void Gnn<T>::edge_block_forward(const ad::ParamBuffer<T>& params, int m, const ad::RowBuffer<T>& e,
                                ad::RowBuffer<T>& e_next, GnnWorkspace<T>& ws, ad::RowBuffer<T>& x,
                                detail::EdgeBlockSaved<T>* saved) const {
  const ad::Mlp<T>& mlp = blocks_[static_cast<std::size_t>(m)].edge;
  const Index L = config_.latent;
  const auto H = static_cast<std::size_t>(config_.mlp_hidden_layers);
  const auto w0 = params.view(mlp.weight_slice(0));
  const auto w_e = w0.topRows(L);
  const auto b0 = params.view(mlp.bias_slice(0));
  const auto gain = params.view(mlp.norm_gain_slice());
  const auto beta = params.view(mlp.norm_bias_slice());
  const T eps = T(ad::kLayerNormEps);
  const T inv_l = T(1) / T(L);
  const std::span<const std::int32_t> senders = ws.senders.indices();
  const std::span<const std::int32_t> receivers = ws.receivers.indices();
  const auto num_tiles = static_cast<std::ptrdiff_t>(ws.tiles.size());

#pragma omp parallel for schedule(dynamic, 2) if (num_tiles > 1 && e.size() >= kParallelMinWork)
  for (std::ptrdiff_t ti = 0; ti < num_tiles; ++ti) {
    const detail::EdgeTile& t = ws.tiles[static_cast<std::size_t>(ti)];
    detail::EdgeTileScratch<T>& s = ws.tile_scratch[static_cast<std::size_t>(omp_get_thread_num())];
    const Index k0 = t.edge_begin;
    const Index n = t.edge_end - t.edge_begin;
    const auto layer = [&](std::size_t j) {
      return saved ? MatRef<T>(saved->hidden[j].middleRows(k0, n)) : MatRef<T>(s.hidden[j].topRows(n));
    };
    // Split first layer: z_0 = b_0 + (v W_r)[receiver] + (v W_s)[sender] + e W_e.
    {
      MatRef<T> h0 = layer(0);
      for (Index r = 0; r < n; ++r) {
        const auto k = static_cast<std::size_t>(k0 + r);
        h0.row(r) = b0.row(0) + ws.from_receiver.row(receivers[k]) + ws.from_sender.row(senders[k]);
      }
      h0.noalias() += e.middleRows(k0, n) * w_e;
      relu_in_place(h0);
    }
    for (std::size_t j = 1; j < H; ++j) {
      MatRef<T> next = layer(j);
      affine(layer(j - 1), params.view(mlp.weight_slice(static_cast<Index>(j))),
             params.view(mlp.bias_slice(static_cast<Index>(j))), next);
      relu_in_place(next);
    }
    MatRef<T> z = saved ? MatRef<T>(saved->pre_norm.middleRows(k0, n)) : MatRef<T>(s.pre_norm.topRows(n));
    affine(layer(H - 1), params.view(mlp.weight_slice(static_cast<Index>(H))),
           params.view(mlp.bias_slice(static_cast<Index>(H))), z);
    // LayerNorm (as ad::layer_norm_forward), then the residual.
    auto msg = s.out.topRows(n);
    for (Index r = 0; r < n; ++r) {
      const auto zr = z.row(r).array();
      const T mean = zr.sum() * inv_l;
      const T rstd = T(1) / std::sqrt((zr - mean).square().sum() * inv_l + eps);
      if (saved) {
        saved->mean[static_cast<std::size_t>(k0 + r)] = mean;
        saved->rstd[static_cast<std::size_t>(k0 + r)] = rstd;
      }
      msg.row(r).array() = (zr - mean) * rstd * gain.row(0).array() + beta.row(0).array();
      e_next.row(k0 + r) = e.row(k0 + r) + msg.row(r);
    }
    // The tile's receivers: agg = sum of their (enveloped) messages, in edge order.
    const bool weighted = config_.edge_envelope;
    for (Index i = t.node_begin; i < t.node_end; ++i) {
      const auto [r0, r1] = receiver_rows(ws.receivers, t, i);
      auto agg = x.row(i).head(L);
      agg.setZero();
      if (weighted) {
        for (Index r = r0; r < r1; ++r) agg += ws.edge_weight[static_cast<std::size_t>(k0 + r)] * msg.row(r);
      } else {
        for (Index r = r0; r < r1; ++r) agg += msg.row(r);
      }
    }
  }
}

template <class T>
void Gnn<T>::edge_block_backward(const ad::ParamBuffer<T>& params, int m, const ad::RowBuffer<T>& e,
                                 ConstMatRef<T> d_agg, GnnWorkspace<T>& ws, ad::ParamBuffer<T>* dL_dparams) const {
  const ad::Mlp<T>& mlp = blocks_[static_cast<std::size_t>(m)].edge;
  const detail::EdgeBlockSaved<T>& saved = ws.edge_blocks[static_cast<std::size_t>(m)];
  const Index L = config_.latent;
  const auto H = static_cast<std::size_t>(config_.mlp_hidden_layers);
  const auto w_e = params.view(mlp.weight_slice(0)).topRows(L);
  const auto gain = params.view(mlp.norm_gain_slice());
  const T inv_l = T(1) / T(L);
  const std::span<const std::int32_t> receivers = ws.receivers.indices();
  const bool want_params = dL_dparams != nullptr;
  const std::size_t num_tiles = ws.tiles.size();
  const std::size_t num_chunks = std::min(kGradChunks, num_tiles);
  if (want_params) {
    ensure_size(ws.grad_chunks, num_chunks);
    for (std::size_t c = 0; c < num_chunks; ++c) {
      detail::EdgeBlockGrads<T>& g = ws.grad_chunks[c];
      g.w.resize(H + 1);
      g.b.resize(H + 1);
      for (std::size_t j = 0; j <= H; ++j) {
        g.w[j].setZero(L, L);
        g.b[j].setZero(1, L);
      }
      g.gain.setZero(1, L);
      g.bias.setZero(1, L);
    }
  }

#pragma omp parallel for schedule(dynamic, 1) if (num_chunks > 1 && e.size() >= kParallelMinWork)
  for (std::size_t c = 0; c < num_chunks; ++c) {
    detail::EdgeTileScratch<T>& s = ws.tile_scratch[static_cast<std::size_t>(omp_get_thread_num())];
    for (std::size_t ti = c * num_tiles / num_chunks; ti < (c + 1) * num_tiles / num_chunks; ++ti) {
      const detail::EdgeTile& t = ws.tiles[ti];
      const Index k0 = t.edge_begin;
      const Index n = t.edge_end - t.edge_begin;
      // dL/d(msg) = dL/de_{m+1} + u dL/d(agg)[receiver]; with the envelope also dL/du += msg .
      // dL/d(agg)[receiver], msg rebuilt exactly from the saved LayerNorm input and statistics.
      auto d_msg = s.out.topRows(n);
      if (config_.edge_envelope) {
        const auto beta = params.view(mlp.norm_bias_slice());
        for (Index r = 0; r < n; ++r) {
          const auto k = static_cast<std::size_t>(k0 + r);
          const auto da = d_agg.row(receivers[k]);
          const auto msg = (saved.pre_norm.row(k0 + r).array() - saved.mean[k]) * saved.rstd[k] * gain.row(0).array() +
                           beta.row(0).array();
          ws.d_edge_weight[k] += (msg * da.array()).sum();
          d_msg.row(r) = ws.d_edge.row(k0 + r) + ws.edge_weight[k] * da;
        }
      } else {
        for (Index r = 0; r < n; ++r) {
          d_msg.row(r) = ws.d_edge.row(k0 + r) + d_agg.row(receivers[static_cast<std::size_t>(k0 + r)]);
        }
      }
      // Back through LayerNorm (as ad::layer_norm_vjp).
      ad::RowBuffer<T>* cur = &s.d;
      ad::RowBuffer<T>* prev = &s.d_prev;
      {
        auto d = cur->topRows(n);
        for (Index r = 0; r < n; ++r) {
          const T rstd = saved.rstd[static_cast<std::size_t>(k0 + r)];
          const auto xhat = (saved.pre_norm.row(k0 + r).array() - saved.mean[static_cast<std::size_t>(k0 + r)]) * rstd;
          const auto gx = d_msg.row(r).array() * gain.row(0).array();
          const T g_mean = gx.sum() * inv_l;
          const T gx_mean = (gx * xhat).sum() * inv_l;
          d.row(r).array() = rstd * (gx - g_mean - xhat * gx_mean);
          if (want_params) {
            detail::EdgeBlockGrads<T>& g = ws.grad_chunks[c];
            g.gain.row(0).array() += d_msg.row(r).array() * xhat;
            g.bias.row(0) += d_msg.row(r);
          }
        }
      }
      // Layers H .. 1: z_j = h_{j-1} W_j + b_j, h_{j-1} = relu(z_{j-1}).
      for (std::size_t j = H; j >= 1; --j) {
        const auto dz = cur->topRows(n);
        const auto in = saved.hidden[j - 1].middleRows(k0, n);
        if (want_params) {
          detail::EdgeBlockGrads<T>& g = ws.grad_chunks[c];
          g.w[j].noalias() += in.transpose() * dz;
          for (Index r = 0; r < n; ++r) g.b[j].row(0) += dz.row(r);
        }
        auto d_in = prev->topRows(n);
        d_in.noalias() = dz * params.view(mlp.weight_slice(static_cast<Index>(j))).transpose();
        for (Index r = 0; r < n; ++r) d_in.row(r) = (in.row(r).array() > T(0)).select(d_in.row(r), T(0));
        std::swap(cur, prev);
      }
      // The split first layer: W_e and b_0 here, e's adjoint in place, the node products' by
      // receiver here (the tile owns its receivers) and by sender after all tiles.
      const auto dz0 = cur->topRows(n);
      if (want_params) {
        detail::EdgeBlockGrads<T>& g = ws.grad_chunks[c];
        g.w[0].noalias() += e.middleRows(k0, n).transpose() * dz0;
        for (Index r = 0; r < n; ++r) g.b[0].row(0) += dz0.row(r);
      }
      ws.d_edge.middleRows(k0, n).noalias() += dz0 * w_e.transpose();
      ws.d_first_layer.middleRows(k0, n) = dz0;
      for (Index i = t.node_begin; i < t.node_end; ++i) {
        const auto [r0, r1] = receiver_rows(ws.receivers, t, i);
        auto d_r = ws.d_from_receiver.row(i);
        d_r.setZero();
        for (Index r = r0; r < r1; ++r) d_r += dz0.row(r);
      }
    }
  }

  if (want_params) {
    for (std::size_t c = 0; c < num_chunks; ++c) {
      const detail::EdgeBlockGrads<T>& g = ws.grad_chunks[c];
      dL_dparams->view(mlp.weight_slice(0)).topRows(L) += g.w[0];
      for (std::size_t j = 0; j <= H; ++j) {
        if (j > 0) dL_dparams->view(mlp.weight_slice(static_cast<Index>(j))) += g.w[j];
        dL_dparams->view(mlp.bias_slice(static_cast<Index>(j))) += g.b[j];
      }
      dL_dparams->view(mlp.norm_gain_slice()) += g.gain;
      dL_dparams->view(mlp.norm_bias_slice()) += g.bias;
    }
  }
  ad::scatter_add_forward<T>(ws.d_first_layer, ws.senders, ws.d_from_sender);
}

template <class T>
void Gnn<T>::forward(const ad::ParamBuffer<T>& params, ConstMatRef<T> node_feats, ConstMatRef<T> edge_feats,
                     const Graph& graph, GnnWorkspace<T>& ws, MatRef<T> out, ForwardMode mode) const {
  const Index n = node_feats.rows();
  const Index num_edges = graph.num_edges();
  const Index L = config_.latent;
  const int M = config_.message_passing;
  const auto H = static_cast<std::size_t>(config_.mlp_hidden_layers);
  if (node_feats.cols() != config_.node_in) fail("Gnn: node features have {} columns, expected {}", node_feats.cols(), config_.node_in);
  if (edge_feats.rows() != num_edges || edge_feats.cols() != config_.edge_in) {
    fail("Gnn: edge features are {}x{}, expected {}x{}", edge_feats.rows(), edge_feats.cols(), num_edges, config_.edge_in);
  }
  if (out.rows() != n || out.cols() != config_.out_dim) {
    fail("Gnn: output is {}x{}, expected {}x{}", out.rows(), out.cols(), n, config_.out_dim);
  }
  // The index (with its CSR inverse) and the tiles are rebuilt only for a new graph.
  const Index tile_rows = std::max<Index>(1, ws.tile_scalars / L);
  if (ws.senders.n_rows() != n || !std::ranges::equal(ws.senders.indices(), graph.senders) ||
      !std::ranges::equal(ws.receivers.indices(), graph.receivers)) {
    check_graph(graph, n, "Gnn");
    if (!std::ranges::is_sorted(graph.receivers)) fail("Gnn: the graph's receivers are not sorted");
    ws.senders.assign(graph.senders, n);
    ws.receivers.assign(graph.receivers, n);
    ws.tile_target_rows = 0;
  }
  if (ws.tile_target_rows != tile_rows) {
    make_tiles(ws.receivers, tile_rows, ws.tiles);
    ws.tile_target_rows = tile_rows;
    ws.max_tile_rows = 0;
    for (const detail::EdgeTile& t : ws.tiles) ws.max_tile_rows = std::max(ws.max_tile_rows, t.edge_end - t.edge_begin);
  }
  ws.num_nodes = -1;  // no valid forward until this one completes
  ws.mode = mode;

  const bool training = mode == ForwardMode::kTraining;
  const auto blocks_stored = static_cast<std::size_t>(training ? M : 1);
  ensure_size(ws.node_latents, blocks_stored + (training ? 1 : 0));
  ensure_size(ws.edge_latents, blocks_stored + (training ? 1 : 0));
  ensure_size(ws.node_inputs, blocks_stored);
  ensure_size(ws.node_blocks, blocks_stored);
  if (training) ensure_size(ws.edge_blocks, static_cast<std::size_t>(M));
  prepare_tile_scratch(ws.tile_scratch, ws.max_tile_rows, L, H);

  if (config_.edge_envelope) {
    ws.edge_weight.resize(static_cast<std::size_t>(num_edges));
    for (Index k = 0; k < num_edges; ++k) ws.edge_weight[static_cast<std::size_t>(k)] = edge_envelope(edge_feats(k, kEdgeNormColumn));
  }
  ws.node_latents[0].resize(n, L);
  ws.edge_latents[0].resize(num_edges, L);
  node_encoder_.forward(params, node_feats.leftCols(config_.encoder_in()), ws.node_encoder, ws.node_latents[0]);
  edge_encoder_.forward(params, edge_feats, ws.edge_encoder, ws.edge_latents[0]);

  ws.node_update.resize(n, L);
  ws.from_receiver.resize(n, L);  // RowBuffers are Maps: products do not resize them
  ws.from_sender.resize(n, L);
  for (int m = 0; m < M; ++m) {
    const auto um = static_cast<std::size_t>(m);
    const std::size_t in = training ? um : 0;
    const std::size_t next = training ? um + 1 : 0;
    const ad::RowBuffer<T>& v = ws.node_latents[in];
    const ad::RowBuffer<T>& e = ws.edge_latents[in];
    ad::RowBuffer<T>& v_next = ws.node_latents[next];
    ad::RowBuffer<T>& e_next = ws.edge_latents[next];
    v_next.resize(n, L);
    e_next.resize(num_edges, L);
    ad::RowBuffer<T>& x = ws.node_inputs[in];
    x.resize(n, 2 * L);
    detail::EdgeBlockSaved<T>* saved = training ? &ws.edge_blocks[um] : nullptr;
    if (saved) {
      saved->hidden.resize(H);
      for (ad::RowBuffer<T>& h : saved->hidden) h.resize(num_edges, L);
      saved->pre_norm.resize(num_edges, L);
      saved->mean.resize(static_cast<std::size_t>(num_edges));
      saved->rstd.resize(static_cast<std::size_t>(num_edges));
    }

    // The node halves of the split first edge layer, then the fused edge MLP, which also writes
    // agg into x's first L columns (inference: e is updated in place).
    const auto w0 = params.view(blocks_[um].edge.weight_slice(0));
    ws.from_receiver.noalias() = v * w0.middleRows(L, L);
    ws.from_sender.noalias() = v * w0.middleRows(2 * L, L);
    edge_block_forward(params, m, e, e_next, ws, x, saved);

    for_rows(n, L, [&](Index i) { x.row(i).tail(L) = v.row(i); });
    blocks_[um].node.forward(params, x, ws.node_blocks[in], ws.node_update);
    add<T>(v, ws.node_update, v_next);
  }
  const std::size_t last = training ? static_cast<std::size_t>(M) : 0;
  if (!config_.pairwise_decoder) {
    decoder_.forward(params, ws.node_latents[last], ws.decoder, out);
  } else {
    ws.pair_out.resize(num_edges, config_.out_dim);
    const bool stepped = config_.contact_slots > 0 && config_.contact_step != ContactStep::kFree;
    if (config_.contact_slots > 0) {
      gather_contacts(config_, node_feats, ws.node_latents[last], ws);
      ws.node_out.resize(static_cast<Index>(ws.contact_node.size()), 1);
      decoder_.forward(params, ws.head_in, ws.decoder, ws.node_out);
    } else {
      ws.node_out.resize(n, config_.out_dim);
      decoder_.forward(params, ws.node_latents[last], ws.decoder, ws.node_out);
    }
    pair_decoder_->forward(params, ws.edge_latents[last], ws.pair_decoder, ws.pair_out);
    const Eigen::Matrix<T, 1, Eigen::Dynamic> offset =
        Eigen::Map<const Eigen::RowVector3d>(config_.out_offset.data()).cast<T>();
    if (stepped) {
      for (Index i = 0; i < n; ++i) out.row(i) = offset;  // the contacts act after the pair terms, below
    } else if (config_.contact_slots > 0) {
      // out_i = offset + sum over i's contacts of t s sigma S^-1 n (contacts are in node order).
      for (Index i = 0; i < n; ++i) out.row(i) = offset;
      const Eigen::Matrix<T, 1, 3> scale = head_direction_scale<T>(config_);
      for (std::size_t k = 0; k < ws.contact_node.size(); ++k) {
        const Index i = ws.contact_node[k];
        const auto slot = node_feats.row(i).segment(slot_column(config_, ws.contact_slot[k]), kContactSlotWidth);
        const T ts = slot[0] * ws.node_out(static_cast<Index>(k), 0);
        for (int a = 0; a < 3; ++a) out(i, a) += ts * slot[1 + a] * scale[a];
      }
    } else if (config_.contact_column >= 0) {
      const Eigen::Matrix<T, 3, 1> S = Eigen::Map<const Eigen::Vector3d>(config_.out_scale.data()).cast<T>();
      for (Index i = 0; i < n; ++i) {
        const Eigen::Matrix<T, 3, 1> u = S.cwiseProduct(ws.node_out.row(i).transpose());
        const Eigen::Matrix<T, 3, 1> y = contact_matrix<T>(node_feats, i, config_.contact_column) * u;
        for (int a = 0; a < 3; ++a) out(i, a) = offset[a] + y[a] / S[a];
      }
    } else {
      for (Index i = 0; i < n; ++i) {
        const T g = config_.gate_column >= 0 ? node_feats(i, config_.gate_column) : T(1);
        out.row(i) = offset + g * ws.node_out.row(i);
      }
    }
    // One serial pass in edge order: the sums' order, and so their rounding, is fixed.
    for (Index k = 0; k < num_edges; ++k) {
      const T u = config_.edge_envelope ? ws.edge_weight[static_cast<std::size_t>(k)] : T(1);
      out.row(graph.receivers[static_cast<std::size_t>(k)]) += u * ws.pair_out.row(k);
      out.row(graph.senders[static_cast<std::size_t>(k)]) -= u * ws.pair_out.row(k);
    }
    if (stepped) {
      const Eigen::Matrix<T, 3, 1> S = Eigen::Map<const Eigen::Vector3d>(config_.out_scale.data()).cast<T>();
      const Eigen::Matrix<T, 3, 1> mean = Eigen::Map<const Eigen::Vector3d>(config_.out_mean.data()).cast<T>();
      ws.pre_contact.resize(n, 3);
      for (Index i = 0; i < n; ++i) ws.pre_contact.row(i) = out.row(i);
      for (std::size_t k0 = 0, k1 = 0; k0 < ws.contact_node.size(); k0 = k1) {
        const Index i = ws.contact_node[k0];
        for (k1 = k0; k1 < ws.contact_node.size() && ws.contact_node[k1] == i; ++k1) {}
        Eigen::Matrix<T, 3, 1> y;
        for (int a = 0; a < 3; ++a) y[a] = S[a] * out(i, a) + mean[a];
        apply_contacts<T>(config_, node_feats, ws, k0, k1, y, nullptr);
        for (int a = 0; a < 3; ++a) out(i, a) = (y[a] - mean[a]) / S[a];
      }
    }
  }
  ws.num_nodes = n;
}

template <class T>
void Gnn<T>::backward(const ad::ParamBuffer<T>& params, ConstMatRef<T> node_feats, ConstMatRef<T> edge_feats,
                      GnnWorkspace<T>& ws, ConstMatRef<T> dL_dout, ad::ParamBuffer<T>* dL_dparams,
                      OptMatRef<T> dL_dnode_feats, OptMatRef<T> dL_dedge_feats) const {
  const Index n = node_feats.rows();
  const Index num_edges = edge_feats.rows();
  const Index L = config_.latent;
  const int M = config_.message_passing;
  if (ws.num_nodes < 0 || ws.mode != ForwardMode::kTraining) {
    fail("Gnn::backward: the workspace holds no {} forward pass", to_string(ForwardMode::kTraining));
  }
  if (ws.num_nodes != n || ws.senders.size() != num_edges) {
    fail("Gnn::backward: features are for {} nodes and {} edges, the forward had {} and {}", n, num_edges,
         ws.num_nodes, ws.senders.size());
  }
  if (dL_dout.rows() != n || dL_dout.cols() != config_.out_dim) {
    fail("Gnn::backward: dL_dout is {}x{}, expected {}x{}", dL_dout.rows(), dL_dout.cols(), n, config_.out_dim);
  }
  if (dL_dparams && !dL_dparams->same_layout(params)) fail("Gnn::backward: gradient buffer layout differs from the parameters'");

  zero(ws.d_node, n, L);
  const bool pairwise = config_.pairwise_decoder;
  const Eigen::Matrix<T, 3, 1> S = Eigen::Map<const Eigen::Vector3d>(config_.out_scale.data()).cast<T>();
  const bool head = pairwise && config_.contact_slots > 0;
  const Eigen::Matrix<T, 1, 3> head_scale = head_direction_scale<T>(config_);
  const bool stepped = head && config_.contact_step != ContactStep::kFree;
  if (stepped) {  // the contact step backwards, node by node: dL/dh, dL/d(slot), dL/d(pair sum)
    const auto K = static_cast<Index>(ws.contact_node.size());
    ws.d_node_out.resize(K, 1);
    ws.d_slot.resize(K, kContactSlotWidth);
    ws.d_pair_node.resize(n, 3);
    for (Index i = 0; i < n; ++i) ws.d_pair_node.row(i) = dL_dout.row(i);
    const Eigen::Matrix<T, 3, 1> mean = Eigen::Map<const Eigen::Vector3d>(config_.out_mean.data()).cast<T>();
    const T speed = static_cast<T>(config_.contact_speed_scale);
    for (std::size_t k0 = 0, k1 = 0; k0 < ws.contact_node.size(); k0 = k1) {
      const Index i = ws.contact_node[k0];
      for (k1 = k0; k1 < ws.contact_node.size() && ws.contact_node[k1] == i; ++k1) {}
      // y_0 = S (out_i before the contacts) + mean, as the forward kept it.
      ContactSaved<T> saved;
      Eigen::Matrix<T, 3, 1> y, gy;  // per entry: GCC 12 warns on (and once miscompiled) fixed-size ops on dynamic rows
      for (int a = 0; a < 3; ++a) {
        y[a] = S[a] * ws.pre_contact(i, a) + mean[a];
        gy[a] = dL_dout(i, a) / S[a];
      }
      apply_contacts<T>(config_, node_feats, ws, k0, k1, y, &saved);
      // y_a = y_(a-1) + p n, p = p(h, t, w, u), u = w + y_(a-1) . n, w = v_n speed.
      for (std::size_t k = k1; k-- > k0;) {
        const std::size_t j = k - k0;
        const auto row = static_cast<Index>(k);
        const auto slot = node_feats.row(i).segment(slot_column(config_, ws.contact_slot[k]), kContactSlotWidth);
        const Eigen::Matrix<T, 3, 1> nrm(slot[1], slot[2], slot[3]);
        const ContactPush<T>& push = saved.push[j];
        const T dp = gy.dot(nrm);
        const T du = dp * push.dp_du;
        const Eigen::Matrix<T, 3, 1> dn = push.p * gy + du * saved.y_prev[j];
        ws.d_slot(row, 0) = dp * push.dp_dt;
        for (int a = 0; a < 3; ++a) ws.d_slot(row, 1 + a) = dn[a];
        ws.d_slot(row, 4) = (dp * push.dp_dw + du) * speed;
        ws.d_node_out(row, 0) = dp * push.dp_dh;
        gy += du * nrm;
      }
      for (int a = 0; a < 3; ++a) ws.d_pair_node(i, a) = S[a] * gy[a];
    }
  } else if (head) {  // dL/ds_k = t (sigma S^-1 n) . dL/dout_i
    const auto K = static_cast<Index>(ws.contact_node.size());
    ws.d_node_out.resize(K, 1);
    for (Index k = 0; k < K; ++k) {
      const auto uk = static_cast<std::size_t>(k);
      const auto slot = node_feats.row(ws.contact_node[uk]).segment(slot_column(config_, ws.contact_slot[uk]), kContactSlotWidth);
      ws.d_node_out(k, 0) = slot[0] * slot.template segment<3>(1).cwiseProduct(head_scale).dot(dL_dout.row(ws.contact_node[uk]));
    }
  } else if (pairwise && config_.contact_column >= 0) {  // dL/d(decoder output) = S C_i S^-1 dL/dout_i
    ws.d_node_out.resize(n, config_.out_dim);
    for (Index i = 0; i < n; ++i) {
      const Eigen::Matrix<T, 3, 1> gy = dL_dout.row(i).transpose().cwiseQuotient(S);
      const Eigen::Matrix<T, 3, 1> y = contact_matrix<T>(node_feats, i, config_.contact_column) * gy;
      for (int a = 0; a < 3; ++a) ws.d_node_out(i, a) = S[a] * y[a];
    }
  } else if (pairwise) {  // dL/d(decoder output) = g_i dL/dout_i
    ws.d_node_out.resize(n, config_.out_dim);
    for (Index i = 0; i < n; ++i)
      ws.d_node_out.row(i) = (config_.gate_column >= 0 ? node_feats(i, config_.gate_column) : T(1)) * dL_dout.row(i);
  }
  if (head) {
    zero(ws.d_head_in, ws.head_in.rows(), ws.head_in.cols());
    with_scratch(ws.node_vjp_scratch, ws.decoder, [&] {
      decoder_.vjp(params, ws.head_in, ws.decoder, ws.d_node_out, ws.d_head_in, dL_dparams);
    });
    // In contact order (node order): each node's latent adjoint sums its contacts in a fixed order.
    for (std::size_t k = 0; k < ws.contact_node.size(); ++k)
      ws.d_node.row(ws.contact_node[k]) += ws.d_head_in.row(static_cast<Index>(k)).head(L);
  } else {
    with_scratch(ws.node_vjp_scratch, ws.decoder, [&] {
      decoder_.vjp(params, ws.node_latents[static_cast<std::size_t>(M)], ws.decoder,
                   pairwise ? ConstMatRef<T>(ws.d_node_out) : dL_dout, ws.d_node, dL_dparams);
    });
  }
  zero(ws.d_edge, num_edges, L);
  if (config_.edge_envelope) ws.d_edge_weight.assign(static_cast<std::size_t>(num_edges), T(0));
  if (pairwise) {  // dL/dphi_k = u_k (dL/dout_receiver - dL/dout_sender), dL/du_k = phi_k . (the same)
    ws.d_pair_out.resize(num_edges, config_.out_dim);
    // With a contact step the pair sums' adjoint is the contact step's, not dL/dout's.
    const ConstMatRef<T> g = stepped ? ConstMatRef<T>(ws.d_pair_node) : dL_dout;
    for (Index k = 0; k < num_edges; ++k) {
      const auto uk = static_cast<std::size_t>(k);
      const auto diff = (g.row(ws.receivers.indices()[uk]) - g.row(ws.senders.indices()[uk])).eval();
      const T u = config_.edge_envelope ? ws.edge_weight[uk] : T(1);
      ws.d_pair_out.row(k) = u * diff;
      if (config_.edge_envelope) ws.d_edge_weight[uk] += ws.pair_out.row(k).dot(diff);
    }
    with_scratch(ws.edge_vjp_scratch, ws.pair_decoder, [&] {
      pair_decoder_->vjp(params, ws.edge_latents[static_cast<std::size_t>(M)], ws.pair_decoder, ws.d_pair_out, ws.d_edge,
                         dL_dparams);
    });
  }
  ws.d_first_layer.resize(num_edges, L);
  prepare_tile_scratch(ws.tile_scratch, ws.max_tile_rows, L, static_cast<std::size_t>(config_.mlp_hidden_layers));
  ws.d_from_receiver.resize(n, L);
  ws.d_from_sender.resize(n, L);
  // Invariant at the top of iteration m: d_node = dL/dv_{m+1}, d_edge = dL/de_{m+1}.
  for (int m = M - 1; m >= 0; --m) {
    const auto um = static_cast<std::size_t>(m);
    const ad::RowBuffer<T>& v = ws.node_latents[um];

    // v_{m+1} = v_m + node_mlp([agg_m, v_m]).
    zero(ws.d_node_inputs, n, 2 * L);
    with_scratch(ws.node_vjp_scratch, ws.node_blocks[um], [&] {
      blocks_[um].node.vjp(params, ws.node_inputs[um], ws.node_blocks[um], ws.d_node, ws.d_node_inputs, dL_dparams);
    });
    for_rows(n, L, [&](Index i) { ws.d_node.row(i) += ws.d_node_inputs.row(i).tail(L); });

    // e_{m+1} = e_m + msg_m and agg_m = msg_m summed by receiver; then the node products.
    edge_block_backward(params, m, ws.edge_latents[um], ws.d_node_inputs.leftCols(L), ws, dL_dparams);
    const Index w0 = blocks_[um].edge.weight_slice(0);
    const auto w = params.view(w0);
    ad::linear_vjp<T>(v, w.middleRows(L, L), ws.d_from_receiver, ws.d_node, grad_rows(dL_dparams, w0, L, L), nullptr);
    ad::linear_vjp<T>(v, w.middleRows(2 * L, L), ws.d_from_sender, ws.d_node, grad_rows(dL_dparams, w0, 2 * L, L),
                      nullptr);
  }
  const Index enc = config_.encoder_in();
  with_scratch(ws.node_vjp_scratch, ws.node_encoder, [&] {
    node_encoder_.vjp(params, node_feats.leftCols(enc), ws.node_encoder, ws.d_node,
                      dL_dnode_feats ? OptMatRef<T>(dL_dnode_feats->leftCols(enc)) : OptMatRef<T>(nullptr), dL_dparams);
  });
  with_scratch(ws.edge_vjp_scratch, ws.edge_encoder, [&] {
    edge_encoder_.vjp(params, edge_feats, ws.edge_encoder, ws.d_edge, dL_dedge_feats, dL_dparams);
  });
  if (pairwise && config_.gate_column >= 0 && dL_dnode_feats) {
    for (Index i = 0; i < n; ++i)
      (*dL_dnode_feats)(i, config_.gate_column) += dL_dout.row(i).dot(ws.node_out.row(i));
  }
  if (pairwise && config_.contact_column >= 0 && dL_dnode_feats) {
    // out_i += S^-1 C u, u = S d: dL/dC_ab = gy_a u_b, gy = S^-1 dL/dout_i; C is symmetric, so an
    // off-diagonal column collects both of its entries.
    const Index c = config_.contact_column;
    for (Index i = 0; i < n; ++i) {
      const Eigen::Matrix<T, 3, 1> gy = dL_dout.row(i).transpose().cwiseQuotient(S);
      const Eigen::Matrix<T, 3, 1> u = S.cwiseProduct(ws.node_out.row(i).transpose());
      auto d = dL_dnode_feats->row(i);
      d(c + 0) += gy[0] * u[0];
      d(c + 1) += gy[1] * u[1];
      d(c + 2) += gy[2] * u[2];
      d(c + 3) += gy[0] * u[1] + gy[1] * u[0];
      d(c + 4) += gy[0] * u[2] + gy[2] * u[0];
      d(c + 5) += gy[1] * u[2] + gy[2] * u[1];
    }
  }
  if (stepped && dL_dnode_feats) {
    // The contact step's own slot gradients, then the head's input path (t, v_n, n_z).
    for (std::size_t k = 0; k < ws.contact_node.size(); ++k) {
      const Index i = ws.contact_node[k], row = static_cast<Index>(k);
      const Index col = slot_column(config_, ws.contact_slot[k]);
      auto d = dL_dnode_feats->row(i);
      for (int a = 0; a < kContactSlotWidth; ++a) d(col + a) += ws.d_slot(row, a);
      d(col) += ws.d_head_in(row, L);
      d(col + 3) += ws.d_head_in(row, L + 2);
      d(col + 4) += ws.d_head_in(row, L + 1);
    }
  } else if (head && dL_dnode_feats) {
    // out_i += t s sigma S^-1 n, s = head([v, t, v_n, n_z]): dL/dt = s h + dL/d(head t),
    // dL/dn = t s sigma S^-1 dL/dout_i (+ dL/d(head n_z) on z), dL/dv_n = dL/d(head v_n), with
    // h = sigma S^-1 n . dL/dout_i.
    for (std::size_t k = 0; k < ws.contact_node.size(); ++k) {
      const Index i = ws.contact_node[k], row = static_cast<Index>(k);
      const Index col = slot_column(config_, ws.contact_slot[k]);
      const auto slot = node_feats.row(i).segment(col, kContactSlotWidth);
      const Eigen::Matrix<T, 1, 3> gs = dL_dout.row(i).cwiseProduct(head_scale);
      const T s_k = ws.node_out(row, 0);
      auto d = dL_dnode_feats->row(i);
      d(col) += s_k * slot.template segment<3>(1).dot(gs) + ws.d_head_in(row, L);
      d.template segment<3>(col + 1) += (slot[0] * s_k) * gs;
      d(col + 3) += ws.d_head_in(row, L + 2);
      d(col + 4) += ws.d_head_in(row, L + 1);
    }
  }
  if (config_.edge_envelope && dL_dedge_feats) {
    for (Index k = 0; k < num_edges; ++k)
      (*dL_dedge_feats)(k, kEdgeNormColumn) +=
          ws.d_edge_weight[static_cast<std::size_t>(k)] * edge_envelope_derivative(edge_feats(k, kEdgeNormColumn));
  }
}

template struct GnnWorkspace<float>;
template struct GnnWorkspace<double>;
template class Gnn<float>;
template class Gnn<double>;

}  // namespace surfsup::model
