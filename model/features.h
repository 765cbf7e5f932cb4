#pragma once
// Node and edge features of the learned simulator (DESIGN.md, model/), and their VJP.
//
// Inputs of one step: the last num_velocities + 1 positions of every node (history[0] the oldest,
// history.back() the current one; metres); in SURFSUP mode F and grad F of the surface at the
// current positions; in GNS-baseline mode each node's particle type.
//
// Node features, one row per node, in this column order (NodeFeatureLayout has the offsets):
//   velocities  3 num_velocities  v_k = history[k + 1] - history[k] (m per frame), oldest first,
//                                 each stored as (v_k - vel_mean) / vel_std per dimension
//   accelerations 3 (num_velocities - 1) (history_accelerations) a_k = v_{k+1} - v_k (m per frame^2),
//                                 oldest first, each stored as a_k / acc_scale per dimension
//   walls       6 (wall_features) clip((p - lo) / R, -1, 1) for x, y, z, then
//                                 clip((hi - p) / R, -1, 1); p the current position, [lo, hi] the
//                                 container (smooth_clip: the C1 clip, see below)
//   SURFSUP:    sdf 4             clip(F / R, -1, 1), then grad F (3, as given), or with
//                                 sdf_gradient_taper s(F / R) grad F, s(x) = 1 for x <= 0,
//                                 1 - 3x^2 + 2x^3 on [0, 1], 0 for x >= 1: the features then
//                                 are the constant (1, 0, 0, 0) beyond R of the surface
//   baseline:   types 2           one-hot particle type (fluid, surface)
//   nearness    1 (nearness_feature) w below: 1 at a solid or wall, 0 from R on (the pairwise
//                                 decoder's gate on the node decoder, model/gnn.h, unless the
//                                 contact block gates it; an input feature either way)
//   contact     6 (contact_normals) the symmetric 3 x 3 matrix
//                                 C = sum over the walls k of t_a(x_k) n_k n_k^T + t_a(F / R) grad F grad F^T
//                                 (t_a the nearness ramp below, n_k the wall's axis, the SDF term in
//                                 SURFSUP mode only) as Cxx, Cyy, Czz, Cxy, Cxz, Cyz: zero from R of
//                                 every solid and wall, C1, and its range the span of the normals
//                                 of the solids and walls within R
//   contact slots 5 per slot (contact_head) one slot per wall (lower x, y, z, upper x, y, z;
//                                 with wall_features) and, in SURFSUP mode, one for the surface,
//                                 in that order, each (t, n_x, n_y, n_z, v_n): t the nearness ramp
//                                 below of that solid (0 from R on), n its normal into the fluid
//                                 (the wall's axis, +e_d at a lower wall and -e_d at an upper one;
//                                 grad F for the surface, as given), and v_n = v . n / mean(vel_std)
//                                 with v the current velocity (the last history step), negative
//                                 for a particle moving towards the contact. n and v_n
//                                 are written whatever t: only the contact head reads these
//                                 columns (model/gnn.h), and only of slots with t > 0
// Edge features, one row per edge in Graph order, 4 columns: d = (p_sender - p_receiver) / R at the
// current positions (3), then |d|; with relative_velocities 3 num_velocities more, the sender's
// velocities relative to the receiver's, (v_k,sender - v_k,receiver) / vel_std, oldest first.
//
// relative_velocities (Galilean-invariant inputs): the velocity block of a node is then
// w v_k / vel_std (no mean subtracted), where w in [0, 1] is how near the node is to a solid:
// w = 1 - (1 - t(F / R)) prod_walls (1 - t(wall distance / R)), t the taper of sdf_gradient_taper
// (1 at and inside a solid, 0 from R on, C1), or with nearness_onset a > 0 that taper stretched
// over [a, 1] and 1 below a; F only in SURFSUP mode, the walls only with
// wall_features. A node farther than R from every solid and wall therefore sees no absolute
// velocity: its inputs are the same in every frame moving uniformly, as the truth's forces are
// (SPH's pressure and viscosity depend on relative positions and velocities; only the solids are
// at rest in one frame). The GNS baseline's kinematic surface particles, at rest, enter through
// the edges' relative velocities.
//
// GNS baseline: the node set is the fluid particles and the kinematic surface particles (their
// history is given like the fluid's; a static surface has zero velocities). The particle type
// enters as one-hot columns instead of a separate embedding table: the node encoder's first layer
// maps a one-hot row to a learned vector per type (rows of node_encoder/linear_0/w), which is what
// a learned embedding concatenated to the features and fed through that layer contributes.
//
// Derivatives: clip(x, -1, 1) has derivative 1 on [-1, 1] (ends included) and 0 outside; |d| has
// derivative 0 at d = 0 (self-edges, where d is identically zero). Features are computed in double
// and stored as T (float for the network, double for gradient checks); the VJP reads T adjoints and
// adds double ones.
#include <cstdint>
#include <span>
#include <string_view>

#include <Eigen/Core>

#include "ad/types.h"
#include "model/radius_graph.h"

namespace surfsup::model {

enum class FeatureMode { kSurfsup, kGnsBaseline };
std::string_view to_string(FeatureMode mode);  // "surfsup", "gns_baseline"
// Throws Error listing the allowed names.
FeatureMode parse_feature_mode(std::string_view text);

// Node types of the GNS baseline (the one-hot column index).
enum class ParticleType : std::int32_t { kFluid = 0, kSurface = 1 };
inline constexpr Eigen::Index kNumParticleTypes = 2;

struct FeatureConfig {
  FeatureMode mode = FeatureMode::kSurfsup;
  double radius = 0.045;    // R (m): graph radius and feature scale
  int num_velocities = 5;   // history holds num_velocities + 1 positions
  Eigen::Vector3d vel_mean = Eigen::Vector3d::Zero();  // m per frame
  Eigen::Vector3d vel_std = Eigen::Vector3d::Ones();   // m per frame, > 0
  bool wall_features = true;
  Eigen::Vector3d container_lo = Eigen::Vector3d::Zero();  // m
  Eigen::Vector3d container_hi = Eigen::Vector3d::Ones();  // m, > lo when wall_features
  // SURFSUP: taper grad F to zero at F = R (C1), so that a particle beyond R of the surface sees
  // nothing of it, as the baseline sees surface particles only within R. Off reproduces the
  // models trained before it (tenth session): their grad F reaches every particle, and a far
  // obstacle's direction changes their free flight (results/models/README.md).
  bool sdf_gradient_taper = false;
  // SURFSUP: grad F read as the central difference of F at +- h along each axis (h in metres;
  // model/sdf_features.h), not the exact gradient, which jumps on the medial set of the solid (the
  // axis of every hole) and whose derivative grows like 1 / distance to it. 0 (the exact gradient)
  // reproduces the models trained before it (thirty-second session). 0 <= h < radius.
  double sdf_gradient_stencil = 0.0;
  // The clipped features (F / R and the six wall distances / R) reach 1 at R with zero slope
  // (x + x^2 - x^3 on [0, 1] instead of the clip's corner), so a step is C1 where a particle is R
  // from a solid or a wall. Off reproduces the models trained before it (fourteenth session).
  bool smooth_clip = false;
  // The history's accelerations as features of their own, at the scale of the network's output
  // (acc_scale = the model's acc_std): the same information as the velocities, but where a
  // falling particle's history shows g dt^2 = 2.45e-4 m per frame^2 it reads about 0.35, where
  // it reads 0.034 as a difference of two velocity features (vel_std is 30x acc_std). Off
  // reproduces the models trained before it (fifteenth session); results/models/README.md.
  bool history_accelerations = false;
  Eigen::Vector3d acc_scale = Eigen::Vector3d::Ones();  // m per frame^2, > 0
  // Galilean-invariant velocity inputs (above). Off reproduces the models trained before it
  // (seventeenth session): their fall depended on the block's velocity by 0.15-0.2 g per m/s
  // (surfsup free-fall, results/models/README.md).
  bool relative_velocities = false;
  // The nearness w (below) as the last node column, for the pairwise decoder's gate (model/gnn.h,
  // GnnConfig::pairwise_decoder): what a node's own decoder adds is w times its output, so a node
  // farther than R from every solid and wall takes its acceleration from pair forces alone.
  bool nearness_feature = false;
  // Where the nearness starts to fall, as a fraction a of R: w's ramp for one solid or wall is 1
  // up to a R and the taper t stretched over [a R, R] beyond (still 0 from R on, C1 everywhere).
  // 0 (the taper itself) reproduces the models trained before it (twentieth session). With a = 0
  // the gate is 0.24 at the resting bottom layer of the ground truth (2.5 r = 0.69 R at r = 0.025,
  // R = 0.09 m) and 0.10 at 0.8 R, inside the zone where the truth's boundary force acts (F < 4 r),
  // so the decoder must output several times the force it stands for, and a particle's approach
  // speed (w v) is hidden until it is about R / 2 from a wall (results/models/README.md).
  double nearness_onset = 0.0;
  // The contact block (below) as 6 node columns, for the pairwise decoder's contact gate
  // (model/gnn.h, GnnConfig::contact_column): a node's own decoded term then acts only along the
  // normals of the solids and walls within R, as the ground truth's free-slip boundary force does.
  bool contact_normals = false;
  // The contact slots (above), for the pairwise decoder's contact head (model/gnn.h,
  // GnnConfig::contact_slots): a node's own term is then a sum over the solids and walls within R
  // of one learned scalar each, computed in that contact's frame (how near, the speed along its normal,
  // which way gravity points along its normal) and pushed along its normal. One head serves every
  // wall and the surface, so what it learns at the floor (38 % of the training data's contacts)
  // also holds at the lid (0.08 %). Excludes contact_normals (both define the node term).
  bool contact_head = false;

  // Throws Error naming the offending field.
  void validate() const;
};

// Column offsets of the node feature blocks; -1 for a block the mode or config leaves out.
struct NodeFeatureLayout {
  Eigen::Index velocities = 0;
  Eigen::Index accelerations = -1;  // history_accelerations
  Eigen::Index walls = -1;
  Eigen::Index sdf = -1;    // SURFSUP: clip(F / R) here, grad F in the 3 columns after it
  Eigen::Index types = -1;  // baseline
  Eigen::Index nearness = -1;  // nearness_feature
  Eigen::Index contact = -1;   // contact_normals: 6 columns
  Eigen::Index contact_slots = -1;  // contact_head: kContactSlotWidth columns per slot, the last block
  Eigen::Index num_contact_slots = 0;
  Eigen::Index dim = 0;     // total width
};

inline constexpr Eigen::Index kContactSlotWidth = 5;  // t, n (3), v_n
inline constexpr Eigen::Index kEdgeFeatureDim = 4;  // without relative_velocities
inline constexpr Eigen::Index kEdgeNormColumn = 3;  // |d| (in units of R)

struct FeatureInputs {
  std::span<const Positions> history;            // num_velocities + 1 frames, each N x 3
  const Eigen::VectorXd* sdf_values = nullptr;   // SURFSUP: F(p), N
  const Positions* sdf_gradients = nullptr;      // SURFSUP: grad F(p), N x 3
  std::span<const ParticleType> types;           // baseline: N
};

// Where the VJP adds; an empty span or null pointer is skipped. Shapes as in FeatureInputs.
struct FeatureGradients {
  std::span<Positions> history;  // dL/d history[k], all num_velocities + 1 frames
  Eigen::VectorXd* sdf_values = nullptr;
  Positions* sdf_gradients = nullptr;
};

class FeatureBuilder {
 public:
  // Throws Error if the config is invalid.
  explicit FeatureBuilder(const FeatureConfig& config);

  const FeatureConfig& config() const { return config_; }
  const NodeFeatureLayout& layout() const { return layout_; }
  Eigen::Index node_dim() const { return layout_.dim; }
  // kEdgeFeatureDim, plus 3 num_velocities with relative_velocities.
  Eigen::Index edge_dim() const { return edge_dim_; }

  // Overwrites node (N x node_dim()) and edge (E x edge_dim()). Throws Error on inputs of the
  // wrong count or shape, a graph that does not fit them, or a type outside ParticleType.
  template <class T>
  void forward(const FeatureInputs& in, const Graph& graph, ad::MatRef<T> node, ad::MatRef<T> edge) const;

  // Given the forward's inputs and the adjoints of its outputs, adds dL/d(inputs) into `out`.
  // The graph is a constant (no derivative through the neighbour lists).
  template <class T>
  void vjp(const FeatureInputs& in, const Graph& graph, ad::ConstMatRef<T> dL_dnode,
           ad::ConstMatRef<T> dL_dedge, const FeatureGradients& out) const;

 private:
  void check_inputs(const FeatureInputs& in, const Graph& graph) const;

  FeatureConfig config_;
  NodeFeatureLayout layout_;
  Eigen::Index edge_dim_ = kEdgeFeatureDim;
};

}  // namespace surfsup::model
