#pragma once
// One learned simulation step (DESIGN.md, model/) for a Model<T>, and its VJP for the adjoint
// rollout (model/adjoint_rollout.h).
//
// State: the last num_velocities + 1 positions of the fluid particles (history[0] the oldest,
// history.back() the current frame x_t; N x 3, double, metres). One step:
//   SURFSUP:  F, grad F = surface at x_t           (no surface: F = kNoSurfaceDistance, grad F = 0,
//                                                  i.e. the clipped feature reads "far away"; grad F
//                                                  is the model's stencil gradient, model/sdf_features.h)
//   baseline: nodes = fluid particles, then the kinematic surface particles within R of one
//             (model/baseline_graph.h; constant history: zero velocities; never integrated; only
//             fluid rows are returned)
//   graph = radius graph of the nodes at x_t (radius R of the features)
//   a     = Gnn(features) * acc_std + acc_mean      (per fluid particle, m per frame^2)
//   v'    = (x_t - x_{t-1}) + a,  p' = x_t + v'
//   q       = p' - min(F(p') - s, 0) grad F(p')      only with SimulatorOptions::project and a surface
//   x_{t+1} = clamp(q, lo + s, hi - s) per axis      only with project and wall features (the
//                                                    container [lo, hi] of the features)
// The projection pushes a particle that ended inside the solid (or within the skin s of it) back
// along grad F (a first-order projection onto {F >= s}, exact for an exact SDF away from its medial
// axis), then one that ended outside the container back onto its walls (the exact projection onto
// the box). The SPH ground truth does the same after every step, for its surfaces and its container
// walls alike (sph::Solver::push_out), so its spray stops at the container lid; the learned
// model's spray, without the projection, can overshoot it. s = 0 is the plain p - min(F, 0) grad F. The default skin s = 1 um keeps projected particles
// off F = 0 itself: there the SDFs built on length(max(q, 0)) (box, capped cone, funnel, CSG of
// them) evaluate their Hessian H u with an error of order 1e-16 / |F| (0.17 at |F| = 1e-15 for a
// box face, where H = 0), which the adjoint would carry into every resting particle's gradient;
// at |F| = 1e-6 m the error is 1e-10.
//
// Precision: positions, the SDF and the features are double; the network runs in T (float for
// production, double for gradient checks: the same code). The adjoint reads T adjoints out of the
// network and accumulates double ones.
//
// Workspaces (graph cell lists, features, the network's inference and training workspaces, SDF
// buffers) live in the Simulator and are resized only when N or the edge count change, so a warm
// forward allocates nothing. One Simulator per concurrent rollout: it is not thread-safe (it runs
// OpenMP inside). The model, the surface and the surface particles are held by reference and must
// outlive it; the surface's parameters are read at each call (set_params between calls is fine).
#include <span>
#include <vector>

#include <Eigen/Core>

#include "ad/row_buffer.h"
#include "ad/types.h"
#include "model/baseline_graph.h"
#include "model/gnn.h"
#include "model/model.h"
#include "model/radius_graph.h"
#include "model/sdf_features.h"
#include "sdf/sdf.h"

namespace surfsup::model {

// F used in SURFSUP mode when there is no surface: far beyond any feature radius (the feature
// clip(F / R, -1, 1) reads 1), with grad F = 0.
inline constexpr double kNoSurfaceDistance = 1e3;

struct SimulatorOptions {
  bool project = false;       // zero-penetration projection onto the surface and the container
  double projection_skin = 1e-6;  // s (m), >= 0: projected particles land at F = s
};

// Sizes of the last step's graph.
struct StepCounts {
  Eigen::Index nodes = 0;
  Eigen::Index edges = 0;
};

template <class T>
class Simulator {
 public:
  // surface: may be null (SURFSUP: no solid, see kNoSurfaceDistance; both modes: no projection).
  // surface_particles: GNS baseline only, required there (M x 3, metres, M >= 1), null otherwise.
  // Throws Error on a mode / surface_particles mismatch.
  Simulator(const Model<T>& model, const sdf::Sdf* surface, const Positions* surface_particles = nullptr,
            SimulatorOptions options = {});

  const Model<T>& model() const { return *model_; }
  const sdf::Sdf* surface() const { return surface_; }
  const SimulatorOptions& options() const { return options_; }
  int history_length() const { return model_->config().features.num_velocities + 1; }
  // Graph sizes of the last step() or step_vjp() (baseline: nodes include the active surface particles).
  const StepCounts& last_counts() const { return counts_; }

  // next (overwritten, resized to N x 3) = x_{t+1} from history (history_length() frames, N x 3
  // each; next must not alias them). Network in ForwardMode::kInference. Non-finite inputs throw
  // Error from the radius graph; a non-finite output is returned as is (the rollout's status).
  void step(std::span<const Positions> history, Positions& next);

  // Reverse mode of step() at this history: recomputes the step (network in kTraining mode; the
  // graph is a constant) and, given dL_dnext (N x 3), ADDS
  //   dL/d history[k] into dL_dhistory[k]   (history_length() matrices, N x 3 each)
  //   dL/d theta_{which[j]} into (*dL_dtheta)(j)   (the surface's parameters; may be null; size
  //                                                  which.size(), or num_params() for empty which)
  //   dL/d weights into *dL_dweights               (the network's parameters, the model's layout;
  //                                                  may be null; multi-step training)
  // Theta enters through F and grad F at x_t (SURFSUP features) and at p' (projection).
  // Deterministic: the same inputs give the same bits on any thread count, provided Eigen's own
  // GEMM threading is fixed (the adjoint rollout runs with Eigen::setNbThreads(1), see there).
  void step_vjp(std::span<const Positions> history, const Positions& dL_dnext, std::span<Positions> dL_dhistory,
                Eigen::VectorXd* dL_dtheta, const std::vector<int>& which = {},
                ad::ParamBuffer<T>* dL_dweights = nullptr);

  // Bytes held by the workspaces (network workspaces included).
  std::size_t workspace_bytes() const;

 private:
  void check_history(std::span<const Positions> history) const;
  // Graph, features and network output for this history (out_ = normalised accelerations).
  void evaluate(std::span<const Positions> history, ForwardMode mode);
  // p <- p - min(F(p) - s, 0) grad F(p) (no surface: nothing); F and grad F at the unprojected p
  // are left in proj_values_ / proj_gradients_; inside (may be null) gets the projected rows.
  void project_onto_surface(Positions& p, std::vector<Eigen::Index>* inside);
  // The container [lo + s, hi - s] of the features; false without wall features.
  bool container_box(Eigen::RowVector3d& lo, Eigen::RowVector3d& hi) const;
  // p' = 2 x_t - x_{t-1} + a for the fluid rows.
  void integrate(std::span<const Positions> history, Positions& next) const;
  // The node histories the features see: the fluid history itself (SURFSUP) or node_history_.
  std::span<const Positions> node_history(std::span<const Positions> history) const;

  const Model<T>* model_;
  const sdf::Sdf* surface_;
  const Positions* surface_particles_;
  SimulatorOptions options_;
  bool baseline_;
  StepCounts counts_;

  SdfFeatureSampler sdf_sampler_;        // SURFSUP: F and grad F at x_t
  RadiusGraphBuilder graph_builder_;     // SURFSUP
  BaselineGraphBuilder baseline_graph_;  // baseline
  Graph graph_;
  std::vector<Positions> node_history_;  // baseline: fluid rows, then the active surface particles
  std::vector<ParticleType> types_;      // baseline
  Eigen::VectorXd sdf_values_;           // F at x_t (SURFSUP)
  Positions sdf_gradients_;              // grad F at x_t
  ad::Mat<T> node_feats_, out_;
  ad::RowBuffer<T> edge_feats_;  // E changes every step: keeps its capacity
  GnnWorkspace<T> inference_ws_, training_ws_;

  // step_vjp scratch.
  Positions pre_projection_, projected_, proj_points_, proj_dL_dgrad_, proj_dL_dp_, g_;
  Eigen::VectorXd proj_values_, proj_dL_dF_;
  Positions proj_gradients_;
  std::vector<Eigen::Index> inside_;
  ad::Mat<T> dL_dout_, dL_dnode_;
  ad::RowBuffer<T> dL_dedge_;
  Eigen::VectorXd dL_dF_;
  Positions dL_dgrad_;
  std::vector<Positions> dL_dnode_history_;  // baseline: all nodes
};

extern template class Simulator<float>;
extern template class Simulator<double>;

}  // namespace surfsup::model
