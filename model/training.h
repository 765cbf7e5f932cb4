#pragma once
// Training the learned simulator on SPH trajectories (DESIGN.md, model/; GNS training).
//
// One sample: a scene s and a frame t (num_velocities <= t <= frames - 2) drawn uniformly. Input:
// the history p_{t-K..t} (K = num_velocities) with random-walk noise: velocity noise increments
// n'_k ~ N(0, (sigma^2 / K) I) summed over time, position noise n_k their running sums (n at the
// oldest frame is 0), so the last velocity carries noise of std sigma. Target: the acceleration
// that takes the noisy current state to the true next position shifted by the current noise
// (as GNS does: the velocity noise is corrected, the position offset kept),
//   a* = (p_{t+1} + n_t) - 2 (p_t + n_t) + (p_{t-1} + n_{t-1}) = a_true - (n_t - n_{t-1}),
// normalised with the model's acc_mean and acc_std. Loss of one sample: the mean over fluid
// particles and the 3 dimensions of w_i |a_pred - a*|^2 (normalised units), w_i = lambda where
// F(p_i) <= alpha at the noisy current position, else 1 (SURFSUP's near-surface weighting; the
// baseline is weighted the same way so the two losses are comparable); beyond the paper, w_i is
// at least lid_lambda where the particle is within alpha below the container's lid (its max-z
// wall, the model's container_hi.z), which spray reaches in a few particle-frames in 10^4 of the
// data (results/models/README.md); and at least impact_lambda where the particle is within alpha of
// any of the container's six walls and its current (noisy) velocity toward that wall exceeds
// impact_speed: water hitting the floor or a side wall fast, about 3 % of the particle-frames of
// primshapes at 2 m/s, where unweighted models deflect a falling particle along the floor through
// a side wall (results/eval/README.md; the shipped recipes use 20 since the eighth session,
// results/models/README.md).
// Also beyond the paper: with inward_lambda > 1, a particle with F <= alpha has the component of its
// residual along the surface's outward normal (grad F at the noisy current position) weighted
// inward_lambda times more where the prediction lies further into the surface than the target
// (model/inward_loss.h), so that errors toward the surface cost more than errors away from it
// (the shipped recipes: 5).
// And w_i is at least free_lambda where the particle touches nothing: no other node of the graph
// within R (the baseline's surface particles count), F > alpha and farther than alpha from every
// container wall (model/free_flight.h's "free", with alpha for R). Such particles fall at g in the
// data but are rare in it, and the learned models fall at 0.9-1.3 g (results/eval/README.md).
// A batch is B whole graphs;
// its loss and gradient are the means over its samples.
//
// Multi-step loss (rollout_steps = S > 1; issue "Learned simulator v2", item 3): the sample's
// frame t is drawn in [K, frames - 1 - S], the model is rolled out S steps from the same noisy
// history (no projection, model/simulator.h), and the loss is the mean over s = 1 .. S of the
// same weighted squared error on positions,
//   L = (1 / S) sum_s mean_{i,d} w_i ((x_s - x*_s)_{id} / acc_std_d)^2,  x*_s = p_{t+s} + n_t,
// with the weights w_i of the current noisy frame. For S = 1 this is the one-step loss above
// (x_1 - x*_1 = a_pred - a*). Its weight gradient comes from the adjoint rollout
// (model/adjoint_rollout.h) through all S steps: a bias that one step hides under the data's
// scatter grows as s^2 in the positions it leaves behind. The inward weighting is one-step only.
// With rollout_near_one_step, a particle that the truth brings within alpha of a solid (F <= alpha,
// or within alpha of a container wall) at any of the frames t .. t + S keeps the one-step term
// only, at the one-step loss's weight (w_i / (3 N) on s = 1, 0 on s > 1); the others keep the S-step
// mean. The multi-step loss is aimed at errors that accumulate in free motion (a falling block's
// shape, results/models/README.md); near a solid it raised the surface error with its dose
// (3 and 5 steps, twenty-eighth session), and this keeps the one-step loss there.
// Validation stays one-step (validation_loss), so runs with different S compare.
//
// GNS baseline: the graph's nodes are the fluid particles followed by the scene's static surface
// particles within R of the (noisy) fluid (zero velocities, not noised, no loss); two surface
// particles are never joined (model/baseline_graph.h).
//
// Determinism: all random numbers of a step are drawn from one std::mt19937_64 in a fixed order
// (uniforms from the top 53 bits, normals by Box-Muller, no std::*_distribution whose state
// would escape a checkpoint); samples run in parallel on OpenMP threads, one whole graph each
// (each single-threaded inside), and their gradients are summed in sample order. So a run does
// not depend on the thread count, and resuming from a checkpoint continues it bit for bit.
// Data-parallel under MPI (core/cluster.h): every rank draws the whole batch alike, computes the
// samples it owns (i mod ranks) and receives the others' gradients and losses (a broadcast per
// sample from its owner), then sums them in sample order and takes the same Adam step: the
// parameters equal one process's bit for bit on any number of ranks, and step() checks after every
// update that the ranks hold the same bits (an FNV-1a fingerprint, Error if not). Validation
// samples are divided the same way.
#include <cstdint>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "io/hdf5.h"
#include "ad/adam.h"
#include "model/checkpoint.h"
#include "model/model.h"
#include "sdf/sdf.h"

namespace surfsup::model {

// Adam lives in ad/ (the SIREN fit in sdf/ uses it too).
using ad::Adam;
using ad::AdamSettings;

// One trajectory held in memory.
struct TrainingScene {
  std::string name;                           // for messages (e.g. the file)
  io::Tensor3f positions;                     // [frames, N, 3], metres
  std::shared_ptr<const sdf::Sdf> surface;    // not null: every scene has a surface
  Positions surface_particles;                // GNS baseline: K x 3 static particles
};

struct TrainingSettings {
  double noise_std = 3e-4;  // sigma, m per frame, of the last input velocity
  double lambda = 5.0;      // loss weight near the surface
  double alpha = 0.0;       // m; "near" is F <= alpha; 0 means alpha = R
  double lid_lambda = 1.0;  // loss weight within alpha of the container's lid (1: no extra weight)
  double impact_lambda = 1.0;  // loss weight within alpha of a container wall, moving toward it
  double impact_speed = 2.0;   // m/s (> 0): ... faster than this (frames apart by the model's dt)
  double inward_lambda = 1.0;  // >= 1: extra factor on the inward residual where F <= alpha (1: off)
  double free_lambda = 1.0;    // loss weight of a free particle: no other node within R, F > alpha,
                               // farther than alpha from every wall (1: no extra weight)
  int rollout_steps = 1;    // S >= 1: steps of the loss (1: the one-step loss)
  bool rollout_near_one_step = false;  // S > 1: near a solid, the one-step term only (above)
  // d in [0, 1): after every step the average w_avg <- d w_avg + (1 - d) w of the weights is kept
  // (0: off). It does not change the training; it smooths what the batch noise does to the
  // weights over about 1 / (1 - d) steps (results/models/README.md: the free fall swings
  // between checkpoints 29 steps apart).
  double ema_decay = 0.0;
  int batch_size = 2;       // whole graphs per step
  std::uint64_t seed = 1;
  AdamSettings adam;
  int validation_samples = 32;  // fixed (scene, frame) pairs, no noise

  void validate() const;  // Throws Error naming the field.
};

// Per-dimension mean and std of velocities and accelerations (frame differences of fluid
// particles, m per frame and m per frame^2), e.g. from a dataset's index.json.
struct DatasetStatistics {
  Eigen::Vector3d vel_mean = Eigen::Vector3d::Zero(), vel_std = Eigen::Vector3d::Ones();
  Eigen::Vector3d acc_mean = Eigen::Vector3d::Zero(), acc_std = Eigen::Vector3d::Ones();
};

// Folds the statistics and the noise into the model's normalisation: vel_std and acc_std become
// sqrt(std^2 + sigma^2); features.acc_scale = acc_std.
void set_normalization(ModelConfig& config, const DatasetStatistics& stats, double noise_std);

// FNV-1a of the model's float parameters (core/cluster.h): equal bits, equal fingerprint. The
// MPI ranks' check after every step and `train`'s final line use it.
std::uint64_t parameter_fingerprint(const Model<float>& model);

class Trainer {
 public:
  // The model's weights are updated in place; scenes are shared read-only. Throws Error on bad
  // settings, an empty training set, a scene too short for one sample (num_velocities + 2
  // frames), a missing surface, or baseline scenes without surface particles.
  Trainer(Model<float>& model, std::vector<std::shared_ptr<const TrainingScene>> train,
          std::vector<std::shared_ptr<const TrainingScene>> valid, const TrainingSettings& settings);
  ~Trainer();

  // One optimiser step on a fresh batch; returns the batch's mean loss (before the update).
  double step();
  // Mean loss over the fixed validation samples (no noise; the same samples every call).
  // Returns NaN if there is no validation set.
  double validation_loss();

  std::int64_t steps() const { return adam_.steps(); }
  // The weights' moving average (ema_decay > 0; empty otherwise), the model's layout.
  const Eigen::VectorXf& average_weights() const { return ema_; }
  double last_gradient_norm() const { return last_grad_norm_; }
  // Wall seconds of all step() calls so far in this process; of their MPI transfers (the
  // gradient broadcasts and the fingerprint check); and of waiting, before them, for the slowest
  // rank (a barrier). Both 0 in one process.
  double step_seconds() const { return step_seconds_; }
  double communication_seconds() const { return comm_seconds_; }
  double wait_seconds() const { return wait_seconds_; }
  // The optimiser and sampler state (weights are the model's); fills step, seed, rng, Adam and
  // the weights' average.
  void save_state(TrainingState& state) const;
  // Restores what save_state wrote (same model layout). Throws Error on a mismatch. A state
  // without an average (an older checkpoint) starts it from the current weights.
  void restore_state(const TrainingState& state);

  struct Sample {
    int scene = 0;
    int frame = 0;                 // t, the current frame
    std::vector<Positions> noise;  // K + 1 frames of position noise (empty: none)
  };
  // Loss of one sample; adds its gradient times `grad_scale` into dL_dparams if not null.
  // Public for tests (gradient checks of the loss); `scenes` is the train or validation set.
  double sample_loss(const TrainingScene& scene, const Sample& sample, ad::ParamBuffer<float>* dL_dparams,
                     float grad_scale, int worker);
  // The multi-step loss of one sample over `steps` steps (see above); adds its gradient times
  // grad_scale into dL_dparams if not null. steps = 1 is the one-step loss without the inward
  // weighting. Public for tests.
  double rollout_loss(const TrainingScene& scene, const Sample& sample, int steps, ad::ParamBuffer<float>* dL_dparams,
                      float grad_scale, int worker);

 private:
  struct Worker;
  Sample draw_sample(std::mt19937_64& rng, const std::vector<std::shared_ptr<const TrainingScene>>& scenes,
                     bool with_noise) const;
  Worker& worker(int i);
  // The noisy history of a sample into w.history (K + 1 frames).
  void fill_history(const TrainingScene& scene, const Sample& sample, Worker& w) const;
  // The loss weight w_i of each fluid particle at the current (noisy) frame, from w.F, w.graph
  // (its in-degrees, for free_lambda) and w.history; n entries.
  void loss_weights(Eigen::Index n, Worker& w, std::vector<double>& weights) const;

  Model<float>& model_;
  std::vector<std::shared_ptr<const TrainingScene>> train_, valid_;
  TrainingSettings settings_;
  double alpha_;
  Adam adam_;
  std::mt19937_64 rng_;
  std::vector<Sample> valid_samples_;
  std::vector<std::unique_ptr<Worker>> workers_;
  std::vector<ad::ParamBuffer<float>> sample_grads_;
  Eigen::VectorXf ema_;  // empty unless ema_decay > 0
  double last_grad_norm_ = 0.0;
  double step_seconds_ = 0.0, comm_seconds_ = 0.0, wait_seconds_ = 0.0;
};

}  // namespace surfsup::model
