#pragma once
// The encode-process-decode graph network (DESIGN.md, model/), forward and backward.
//
//   v_0 = node_encoder(node features)                 N x L
//   e_0 = edge_encoder(edge features)                 E x L
//   for m = 0 .. M-1 (block m has its own weights):
//     msg_m   = edge_mlp_m([e_m, v_m[receiver], v_m[sender]])       E x L
//     e_{m+1} = e_m + msg_m
//     agg_m   = sum of msg_m over each node's incoming edges        N x L
//               (with edge_envelope: of u(|d|) msg_m, u the smooth cutoff of model/envelope.h
//               read from the edge features' column kEdgeNormColumn, |d| / R)
//     v_{m+1} = v_m + node_mlp_m([agg_m, v_m])
//   out = decoder(v_M)                                 N x out_dim (normalised acceleration)
// or, with pairwise_decoder (momentum-conserving, after Prantl et al. 2022's antisymmetric
// convolutions; issue "Learned simulator v2", item 3):
//   phi  = pair_decoder(e_M)                           E x out_dim, one per directed edge
//   out_i = offset + g_i decoder(v_M)_i + sum_{k: receiver i} u_k phi_k - sum_{k: sender i} u_k phi_k
// g_i the node feature column gate_column (the nearness of model/features.h: 0 from R of every
// solid and wall), u_k the envelope weight (1 without edge_envelope). On a graph whose edges come
// in both directions each pair (i, j) exchanges phi_(j->i) - phi_(i->j) and its negative, so the
// pair terms sum to zero over the nodes: a group of nodes with gate 0 (a block of water in free
// flight) has the mean output `offset` whatever the weights, as SPH's pressure and viscosity
// forces cancel between particle pairs and leave the centre of mass to gravity.
// With contact_column (the contact block of model/features.h, FeatureConfig::contact_normals) the
// node term is S^-1 C_i S decoder(v_M)_i instead of g_i decoder(v_M)_i: C_i the symmetric 3 x 3
// matrix stored in the 6 columns from contact_column (zero from R of every solid and wall, its
// range the span of the normals of those within R), S = diag(out_scale) the output's scale (the
// model's acc_std), so that the node's own acceleration in metres lies in the span of the contact
// normals: no force along a wall, as the ground truth's free-slip boundaries have it.
// With contact_slots (the contact head; model/features.h, FeatureConfig::contact_head) the node
// term is instead a sum over node i's contacts, the slots a of its last contact_slots x 5 node
// feature columns (t_a, n_a, v_n,a) with t_a > 0:
//   s_a   = decoder([v_M,i, t_a, v_n,a, n_a,z])              one scalar per contact
//   out_i = offset + sum_a t_a s_a sigma S^-1 n_a + (pair terms)
// S = diag(out_scale), sigma = the mean of out_scale: in metres the node's own acceleration is
// sum_a t_a s_a sigma n_a, along the normals of what is within R. The decoder (here the contact
// head, input L + 3, output 1) sees a contact in its own frame: how near (t), the speed along its
// normal (v_n, negative towards the contact: n points into the fluid), and gravity along its
// normal (n_z), not which wall or which way the surface faces, so one
// head serves every wall and the surface. The node encoder reads the columns before the slots
// only (a far solid's normal never enters the latents), and a slot with t_a = 0 is not
// evaluated, so a solid beyond R leaves the step bitwise unchanged.
// With contact_step = kInelastic or kPassive the contacts act after the free step, one after
// another in slot order, on y (m / frame^2):
//   y_0   = S (offset + pair terms) + acc_mean                 the step without contacts
//   w_a   = v . n_a                                            the normal velocity it came with (m / frame)
//   u_a   = w_a + y_(a-1) . n_a                                the normal velocity it would leave with
//   y_a   = y_(a-1) + p_a n_a,    out_i = S^-1 (y_last - acc_mean)
// (w_a from the slot's v_n times contact_speed_scale; rho(x) = 0 for x <= 0, x^2 / (2 delta) up to
// delta, x - delta / 2 beyond: C1, <= max(x, 0); delta = contact_softness.)
// kInelastic: the head's scalar h_a is the logit of the share of the approach contact a cancels,
//   p_a = t_a sigmoid(h_a) rho(-u_a): along its normal, at most the approach, never for a particle
//   leaving. Measured, it does not hold resting water: a share sigmoid(h) < 1 leaves each frame a
//   part of the load's approach, which accumulates, so a resting layer sinks (at 10,000 steps every
//   drops and funnels rollout left through the floor). An experiment, not a default.
// kPassive: the free head's push q_a = t_a s_a sigma (metres), bounded so that a contact adds no
//   normal speed (a boundary does no work on the fluid; the truth's DFSPH walls remove approach
//   speed and never bounce a particle faster than it came):
//     a_a  = e (rho(w_a) + rho(-w_a))                          e |w_a| (C1), e = contact_restitution
//     hi_a = rho(a_a - u_a) + delta,   lo_a = -rho(a_a + u_a) - delta
//     p_a  = q_a - rho(q_a - hi_a) + rho(lo_a - q_a)
//   so |u_a + p_a| <= max(e |w_a|, |u_a|) + 3 delta / 2: the push may stop an approach, reverse it
//   with at most the restitution e (1: elastically), carry the load of the step without contacts, and push a resting particle
//   out by at most about delta per frame; where q_a lies within [lo_a, hi_a] the step is the free
//   head's (up to rounding: the sums run in another order). It answers what the free head did
//   with lone fast particles: a push in proportion to the approach with a gain that bounced a
//   particle off the floor faster than it came (13 -> 17 m/s, then 25, 38:
//   results/models/README.md), speeds no training scene holds, where the learned push extrapolates.
// Every MLP has mlp_hidden_layers hidden layers of width L with ReLU; all but the decoder end in
// LayerNorm. The edge MLP's first layer is evaluated split, W_0 = [W_e; W_r; W_s] (rows 0..L,
// L..2L, 2L..3L of "processor/<m>/edge/linear_0/w"):
//   z_0 = e W_e + gather_receiver(v W_r) + gather_sender(v W_s) + b_0,
// so the 3L-wide concatenation never exists and two of its three products cost N rows, not E.
//
// Processor edge MLPs run fused over tiles of whole receivers (GnnWorkspace::tile_scalars): a
// tile's first layer, hidden layers, LayerNorm, residual and its receivers' sums are computed while
// the tile is in cache, and tiles run in parallel on OpenMP threads (Eigen single-threaded inside).
// Their backward likewise, with weight gradients summed per fixed chunk of tiles and the chunks
// added in order, so the edge blocks' results do not depend on the thread count. This needs
// receiver-sorted edges (the Graph contract). The other MLPs (N rows, and the edge encoder) are
// ad::Mlp calls whose GEMMs Eigen parallelises.
//
// Parameters: slices of one ad::ParamBuffer named "node_encoder/...", "edge_encoder/...",
// "processor/<m>/edge/...", "processor/<m>/node/...", "decoder/..." (ad::Mlp's layer names inside).
// The small configuration and the paper's differ only in GnnConfig values.
//
// Workspace: forward keeps its activations in a caller-owned GnnWorkspace. ForwardMode::kInference
// keeps one block's worth and updates latents in place (a rollout step); kTraining keeps every
// block's activations for backward(). Its buffers (ad::RowBuffer, std::vector) keep their
// capacity: steps on graphs no larger than the largest seen allocate nothing, so a rollout whose
// edge count changes every step does not fragment the heap. Float and double are instantiated.
#include <array>
#include <optional>
#include <random>
#include <string_view>
#include <vector>

#include "ad/mlp.h"
#include "ad/params.h"
#include "ad/row_buffer.h"
#include "ad/row_index.h"
#include "ad/types.h"
#include "model/features.h"
#include "model/radius_graph.h"

namespace surfsup::model {

enum class ForwardMode { kInference, kTraining };
std::string_view to_string(ForwardMode mode);  // "inference", "training"

// How the contact head's pushes enter the step (GnnConfig::contact_step, above).
enum class ContactStep { kFree, kInelastic, kPassive };
std::string_view to_string(ContactStep step);  // "free", "inelastic", "passive"
// Throws Error naming the accepted values.
ContactStep parse_contact_step(std::string_view name);

struct GnnConfig {
  ad::Index latent = 128;        // L
  int message_passing = 10;      // M
  int mlp_hidden_layers = 2;
  ad::Index node_in = 0;         // node feature width (FeatureBuilder::node_dim())
  ad::Index edge_in = kEdgeFeatureDim;
  ad::Index out_dim = 3;
  // Weight each message in the aggregation by u(|d| / R) (model/envelope.h), so that a step is
  // smooth where edges enter or leave the graph. Off reproduces the models trained before it.
  bool edge_envelope = false;
  // The pairwise decoder above. gate_column (-1: no gate) and out_offset are not stored in a
  // checkpoint: the Model sets them (the nearness column, the normalised gravity).
  bool pairwise_decoder = false;
  ad::Index gate_column = -1;
  std::array<double, 3> out_offset = {0.0, 0.0, 0.0};
  // The contact gate above (-1: off; it replaces gate_column) and the output scale S it needs.
  // Not stored in a checkpoint either: the Model sets them.
  ad::Index contact_column = -1;
  std::array<double, 3> out_scale = {1.0, 1.0, 1.0};
  // The contact head above: contact_slots slots of 5 columns from contact_slot_column, the last
  // node feature columns (0: off; it replaces gate_column and contact_column). Set by the Model.
  ad::Index contact_slot_column = -1;
  ad::Index contact_slots = 0;
  // The contact step above (stored in a checkpoint), and what kInelastic and kPassive need, set by
  // the Model: v_n's scale (m per frame), delta (m per frame^2) and the output's mean (m per frame^2).
  ContactStep contact_step = ContactStep::kFree;
  // kPassive's restitution e in [0, 1] (stored in a checkpoint when not 1): the largest share of an
  // approach a contact may send back. 1 is the bound as it was first trained (elastic).
  double contact_restitution = 1.0;
  double contact_speed_scale = 1.0;
  double contact_softness = 0.0;
  std::array<double, 3> out_mean = {0.0, 0.0, 0.0};

  // The node encoder's input width: node_in, or the columns before the contact slots.
  ad::Index encoder_in() const { return contact_slots > 0 ? contact_slot_column : node_in; }

  // The shipped configuration (L = 64, M = 5) and the paper's (L = 128, M = 10).
  static GnnConfig small(ad::Index node_in);
  static GnnConfig paper(ad::Index node_in);
  // Throws Error naming the offending field.
  void validate() const;
};

namespace detail {

// A run of whole receivers [node_begin, node_end) and their incoming edges [edge_begin, edge_end).
struct EdgeTile {
  ad::Index edge_begin = 0, edge_end = 0;
  ad::Index node_begin = 0, node_end = 0;
};

// What a processor edge MLP keeps for backward (training): post-ReLU hidden layers, the output
// before LayerNorm and its row statistics, E rows each.
template <class T>
struct EdgeBlockSaved {
  std::vector<ad::RowBuffer<T>> hidden;
  ad::RowBuffer<T> pre_norm;
  std::vector<T> mean, rstd;
};

// One thread's tile buffers (max tile rows x L).
template <class T>
struct EdgeTileScratch {
  std::vector<ad::RowBuffer<T>> hidden;  // inference: the hidden layers
  ad::RowBuffer<T> pre_norm;             // inference: the output before LayerNorm
  ad::RowBuffer<T> out;                  // forward: the messages; backward: dL/d(messages)
  ad::RowBuffer<T> d, d_prev;            // backward: adjoints of consecutive pre-activations
};

// Weight gradients of one processor edge MLP summed over one chunk of tiles: w[0] and b[0] are
// W_e and b_0 of the first layer, w[j] and b[j] layer j's.
template <class T>
struct EdgeBlockGrads {
  std::vector<ad::Mat<T>> w, b;
  ad::Mat<T> gain, bias;
};

}  // namespace detail

// Everything forward() keeps and backward() reuses. Owned by the caller, one per concurrent
// network evaluation; its members are Gnn's business.
template <class T>
struct GnnWorkspace {
  // Latent scalars per edge tile (rows = tile_scalars / L, whole receivers): a performance knob,
  // the default keeps a tile's float matrices at 128 KiB; any value gives the same results up to
  // rounding (tests shrink it to get many tiles on small graphs).
  ad::Index tile_scalars = ad::Index{1} << 15;

  ForwardMode mode = ForwardMode::kInference;
  ad::Index num_nodes = -1;  // of the last forward; -1 before any
  ad::RowIndex senders, receivers;
  std::vector<detail::EdgeTile> tiles;
  ad::Index tile_target_rows = 0;  // edges per tile aimed at (0: tiles not built)
  ad::Index max_tile_rows = 0;
  // Latents: training v_0..v_M and e_0..e_M; inference one of each, updated in place.
  std::vector<ad::RowBuffer<T>> node_latents, edge_latents;
  std::vector<ad::RowBuffer<T>> node_inputs;  // [agg_m, v_m], N x 2L, per block (training) or one
  ad::RowBuffer<T> from_receiver, from_sender;  // v_m W_r and v_m W_s, N x L
  ad::RowBuffer<T> node_update;                 // node_mlp_m output, N x L
  ad::MlpWorkspace<T> node_encoder, edge_encoder, decoder;
  ad::MlpWorkspace<T> pair_decoder;             // pairwise_decoder
  ad::RowBuffer<T> node_out, pair_out;          // decoder(v_M) before the gate (N), phi (E)
  ad::RowBuffer<T> d_node_out, d_pair_out;      // backward: their adjoints
  // Contact head: the contacts (node, slot) with t > 0 in node order, the head's input
  // (K x (L + 3)) and dL/d(input); node_out then holds the K scalars s.
  std::vector<std::int32_t> contact_node, contact_slot;
  ad::RowBuffer<T> head_in, d_head_in;
  // Inelastic contacts, backward: dL/d(pair sum of each node) (N x 3) and dL/d(slot) from the
  // contact step itself (K x 5, before the head's input path).
  ad::RowBuffer<T> d_pair_node, d_slot;
  ad::RowBuffer<T> pre_contact;  // forward: each node's output before the contacts (N x 3)
  std::vector<ad::MlpWorkspace<T>> node_blocks;         // per block (training) or one
  std::vector<detail::EdgeBlockSaved<T>> edge_blocks;   // per block (training only)
  std::vector<detail::EdgeTileScratch<T>> tile_scratch;  // per OpenMP thread
  std::vector<detail::EdgeBlockGrads<T>> grad_chunks;    // per chunk of tiles
  std::vector<T> edge_weight, d_edge_weight;             // envelope u per edge and dL/du (E)
  // Backward scratch.
  ad::RowBuffer<T> d_node, d_edge, d_first_layer, d_node_inputs, d_from_receiver, d_from_sender;
  ad::MlpWorkspace<T> edge_vjp_scratch, node_vjp_scratch;  // shared VJP buffers of the MLPs

  // Bytes held by all of the above (matrix and index storage, at capacity).
  std::size_t bytes() const;
};

template <class T>
class Gnn {
 public:
  // Adds the network's slices (all zero) to params; see init(). Throws Error on a bad config.
  Gnn(ad::ParamBuffer<T>& params, const GnnConfig& config);

  const GnnConfig& config() const { return config_; }
  const ad::Mlp<T>& node_encoder() const { return node_encoder_; }
  const ad::Mlp<T>& edge_encoder() const { return edge_encoder_; }
  const ad::Mlp<T>& edge_mlp(int block) const { return blocks_.at(static_cast<std::size_t>(block)).edge; }
  const ad::Mlp<T>& node_mlp(int block) const { return blocks_.at(static_cast<std::size_t>(block)).node; }
  const ad::Mlp<T>& decoder() const { return decoder_; }
  const ad::Mlp<T>* pair_decoder() const { return pair_decoder_ ? &*pair_decoder_ : nullptr; }

  // Every MLP's ad::Mlp::init, in the order above.
  void init(ad::ParamBuffer<T>& params, std::mt19937_64& rng) const;

  // out (N x out_dim) = the network on node_feats (N x node_in) and edge_feats (E x edge_in, in
  // graph's edge order). Overwrites out and ws. Throws Error on mismatched shapes, or a graph that
  // does not fit N or whose receivers are not sorted.
  void forward(const ad::ParamBuffer<T>& params, ad::ConstMatRef<T> node_feats, ad::ConstMatRef<T> edge_feats,
               const Graph& graph, GnnWorkspace<T>& ws, ad::MatRef<T> out,
               ForwardMode mode = ForwardMode::kInference) const;

  // (pairwise_decoder: also adds into dL/d(node_feats) column gate_column, or the 6 columns from
  // contact_column, or the contact slots' columns.)
  // After a kTraining forward with these node_feats and edge_feats: given dL_dout (N x out_dim),
  // adds dL/dparams into dL_dparams (params' layout) and dL/d(node_feats), dL/d(edge_feats) into
  // the two matrices (with edge_envelope, dL/d(edge_feats) includes the envelope's dependence on
  // the |d| column); any of the three may be null. Overwrites ws's backward scratch.
  void backward(const ad::ParamBuffer<T>& params, ad::ConstMatRef<T> node_feats, ad::ConstMatRef<T> edge_feats,
                GnnWorkspace<T>& ws, ad::ConstMatRef<T> dL_dout, ad::ParamBuffer<T>* dL_dparams,
                ad::OptMatRef<T> dL_dnode_feats, ad::OptMatRef<T> dL_dedge_feats) const;

 private:
  struct Block {
    ad::Mlp<T> edge;
    ad::Mlp<T> node;
  };
  static std::vector<Block> make_blocks(ad::ParamBuffer<T>& params, const GnnConfig& config);
  // Processor edge MLP of block m over all tiles: e_next = e + msg, agg (x's first L columns) =
  // msg summed per receiver; saved (training) keeps the activations. e_next may be e.
  void edge_block_forward(const ad::ParamBuffer<T>& params, int m, const ad::RowBuffer<T>& e,
                          ad::RowBuffer<T>& e_next, GnnWorkspace<T>& ws, ad::RowBuffer<T>& x,
                          detail::EdgeBlockSaved<T>* saved) const;
  // Its backward: ws.d_edge holds dL/de_{m+1} and becomes dL/de_m; d_agg is dL/d(agg).
  // Overwrites ws.d_from_receiver and ws.d_from_sender with dL/d(v W_r) and dL/d(v W_s); adds the
  // MLP's parameter gradients into dL_dparams if given, all but the W_r and W_s rows of its first
  // weight (the caller's, through the node products).
  void edge_block_backward(const ad::ParamBuffer<T>& params, int m, const ad::RowBuffer<T>& e,
                           ad::ConstMatRef<T> d_agg, GnnWorkspace<T>& ws, ad::ParamBuffer<T>* dL_dparams) const;

  // Declaration order is construction order, and so the order of the parameter slices.
  GnnConfig config_;
  ad::Mlp<T> node_encoder_;
  ad::Mlp<T> edge_encoder_;
  std::vector<Block> blocks_;
  ad::Mlp<T> decoder_;
  std::optional<ad::Mlp<T>> pair_decoder_;  // pairwise_decoder: slices after the decoder's
};

extern template struct GnnWorkspace<float>;
extern template struct GnnWorkspace<double>;
extern template class Gnn<float>;
extern template class Gnn<double>;

}  // namespace surfsup::model
