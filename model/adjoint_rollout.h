#pragma once
// Adjoint (reverse-mode) gradients of an objective of a learned rollout (DESIGN.md, "The adjoint
// rollout"): J(frames) and dJ/dtheta (surface parameters), dJ/d(initial history) and, for a start
// from positions and velocities, dJ/d(initial positions) and dJ/d(initial velocities).
//
// The rollout is x_{t+1} = step(x_{t-K} .. x_t; theta), K = num_velocities (model/simulator.h),
// frames 0 .. T as in model/rollout.h. With lambda_j = dJ/dx_j (total), the reverse pass walks
// t = T-1 .. 0: lambda_{t+1} is complete once every step reading x_{t+1} (t+1 .. t+K+1) has been
// reversed, and Simulator::step_vjp adds its share into lambda_{t-K} .. lambda_t and dJ/dtheta.
// Reversed: the projection, the integrator, the network (Gnn::backward with input gradients), the
// features (velocities, walls, edges) and the SDF features (grad_p F and H u into positions, dF/dtheta
// and u . d(grad F)/dtheta into theta). Neighbour lists are constants of each step (rebuilt on the
// way back, from the same positions, so they are the forward's).
//
// Memory: only positions are stored; each step's activations are recomputed on the way back.
// checkpoint_every = k keeps the frames of every k-th state (the K+1 frames step s reads, s = 0, k,
// 2k, ..) and recomputes each segment's k - 1 intermediate frames forward before reversing it:
// stored states O((T / k) (K + 1) N + k N), one extra forward step per step for k > 1; k = 1 stores
// every frame once (T + K + 1 frames, no recomputation of states). Plus the frames the objective
// reads, one step's network activations (the training workspace) and K + 2 adjoint frames. The
// recomputed frames are bitwise the forward's, so every k gives the same gradient.
//
// Determinism: all reductions run in a fixed order (radius graph, Gnn edge tiles, feature and SDF
// VJPs). Eigen's multithreaded GEMM blocks its products by thread count, so both passes run with
// Eigen::setNbThreads(1) (restored after): the per-node GEMMs run on one thread, while the edge
// tiles (most of the work), the graph and the per-particle loops still use every OpenMP thread.
// The gradient is then bitwise independent of the thread count. Called inside an active OpenMP
// parallel region (the trainer's samples), Eigen's GEMMs and the inner loops are serial already
// and the global Eigen setting is left alone.
//
// Surfaces: one Sdf, the whole solid the network sees, and the indices `which` of its parameters
// wanted in dJ/dtheta. Fixed (non-design) surfaces are children of a union (sdf::Csg) with the
// design: one surface definition feeds the features and the projection exactly as in a plain
// rollout, and Sdf::vjp's `which` already restricts the parameter derivatives to the design's
// (param_indices() maps names such as "children.0.radius" to indices). theta is the surface's
// current parameter vector (set_params before the call).
//
// Precision: float networks for production, double for checks (the same code); positions, SDF,
// features and the accumulated adjoints are double.
#include <functional>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "model/model.h"
#include "model/rollout.h"
#include "model/simulator.h"
#include "sdf/sdf.h"

namespace surfsup::model {

// An objective of the trajectory. `frames`: the distinct frame indices it reads, each in [0, T].
// `evaluate(x, dJ_dx)`: x[i] is frame frames[i] (N x 3); returns J and writes dJ/d(frame frames[i])
// into dJ_dx[i] (they arrive zeroed, N x 3; adding into them is fine).
struct TrajectoryObjective {
  std::vector<int> frames;
  std::function<double(std::span<const Positions> x, std::span<Positions> dJ_dx)> evaluate;
};

struct AdjointOptions {
  RolloutOptions rollout;    // projection, container check (as model::rollout)
  int checkpoint_every = 1;  // k >= 1, see above
  // Also dJ/d(network weights) (AdjointResult::dJ_dweights): multi-step training
  // (model/training.h) differentiates a rollout with respect to the model itself.
  bool weight_gradients = false;
  // Per-frame damping of the adjoint, in [0, 1]; 1 (the default) is the exact gradient. With
  // damping < 1 the share of lambda_{t+1} that reversed step t carries back into a frame it read,
  // x_{t+1-g} (g = 1 .. K + 1 frames back), is multiplied by damping^g, so any path from the
  // design at step s to the objective at frame f >= s + 1 counts damping^(f - s - 1): the gradient
  // of J through the design's recent effect on each frame, horizon H = -1 / ln(damping) frames
  // (truncated backpropagation through time, smoothly). It is not the derivative of J: where the
  // rollout is chaotic the exact adjoint grows exponentially with the frames and damping holds it
  // (results/design/landscapes.md, thirtieth session). dJ_dhistory and dJ_dweights are damped
  // alike; 0 keeps each frame's one-step term only.
  double damping = 1.0;
  // Called once between the forward and the reverse pass (benchmarks read peak memory there).
  std::function<void()> after_forward;
};

struct AdjointResult {
  RolloutStatus status;  // of the forward rollout; gradients are computed only when it completed
  bool completed = false;             // all T steps ran (status ok, or a leave without stop_on_leave)
  double J = std::numeric_limits<double>::quiet_NaN();
  std::vector<int> which;             // the parameter indices of dJ_dtheta
  Eigen::VectorXd dJ_dtheta;          // which.size()
  Eigen::VectorXd dJ_dweights;        // model.params().size() with weight_gradients, else empty
  std::vector<Positions> dJ_dhistory; // K + 1 frames, N x 3 (dJ/d history[k])
  // From positions and velocities (adjoint_rollout_from_velocity only; else empty):
  Positions dJ_dpositions, dJ_dvelocities;  // N x 3 (velocities in m per frame)
  double forward_seconds = 0, backward_seconds = 0;
  std::size_t stored_bytes = 0;     // the most bytes of stored and recomputed frames held at once
  std::size_t workspace_bytes = 0;  // the simulator's workspaces after the reverse pass
};

// Maps parameter names of `surface` to indices (Sdf::param_index; throws Error on an unknown name).
std::vector<int> param_indices(const sdf::Sdf& surface, const std::vector<std::string>& names);

// J and its gradients for T = num_steps >= 1 steps from `history` (num_velocities + 1 frames).
// surface may be null only when `which` is empty (dJ_dtheta is then empty); surface_particles as in
// Simulator (GNS baseline). `which` must hold distinct valid indices (empty = no theta gradient).
// Throws Error on invalid input (shapes, frame indices, k < 1, damping outside [0, 1], an objective
// gradient of the wrong shape); a forward rollout that fails returns its status with J NaN and no gradients.
template <class T>
AdjointResult adjoint_rollout(const Model<T>& model, const sdf::Sdf* surface, const std::vector<int>& which,
                              std::span<const Positions> history, int num_steps, const TrajectoryObjective& objective,
                              const AdjointOptions& options = {}, const Positions* surface_particles = nullptr);

// The same from positions and velocities (m per frame) through history_from_velocity
// (model/rollout.h); also fills dJ_dpositions = sum_k dJ/dhistory[k] and
// dJ_dvelocities = -sum_k (K - k) dJ/dhistory[k].
template <class T>
AdjointResult adjoint_rollout_from_velocity(const Model<T>& model, const sdf::Sdf* surface,
                                            const std::vector<int>& which, const Positions& positions,
                                            const Positions& velocities, int num_steps,
                                            const TrajectoryObjective& objective, const AdjointOptions& options = {},
                                            const Positions* surface_particles = nullptr);

}  // namespace surfsup::model
