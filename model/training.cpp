#include "model/training.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numbers>
#include <sstream>

#include <omp.h>

#include "core/cluster.h"
#include "core/error.h"
#include "model/adjoint_rollout.h"
#include "model/baseline_graph.h"
#include "model/free_flight.h"
#include "model/inward_loss.h"
#include "model/radius_graph.h"
#include "model/sdf_features.h"

namespace surfsup::model {
namespace {

// Uniform in [0, 1) from the top 53 bits (platform-independent).
double uniform01(std::mt19937_64& rng) { return static_cast<double>(rng() >> 11) * 0x1.0p-53; }

// Standard normal by Box-Muller (one value per call; no cached second value to checkpoint).
double normal(std::mt19937_64& rng) {
  const double u1 = 1.0 - uniform01(rng);  // (0, 1]
  const double u2 = uniform01(rng);
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * std::numbers::pi * u2);
}

int uniform_int(std::mt19937_64& rng, int lo, int hi) {  // inclusive
  const double u = uniform01(rng);
  return std::min(hi, lo + static_cast<int>(u * (hi - lo + 1)));
}

Eigen::Vector3d frame_row(const io::Tensor3f& x, int frame, Eigen::Index i) {
  const std::size_t base = (static_cast<std::size_t>(frame) * x.dims[1] + static_cast<std::size_t>(i)) * 3;
  return {x.data[base], x.data[base + 1], x.data[base + 2]};
}

}  // namespace

void TrainingSettings::validate() const {
  if (!(noise_std >= 0) || !std::isfinite(noise_std)) fail("training noise_std = {} must be >= 0", noise_std);
  if (!(lambda > 0) || !std::isfinite(lambda)) fail("training lambda = {} must be positive", lambda);
  if (!(lid_lambda > 0) || !std::isfinite(lid_lambda)) fail("training lid_lambda = {} must be positive", lid_lambda);
  if (!(impact_lambda > 0) || !std::isfinite(impact_lambda))
    fail("training impact_lambda = {} must be positive", impact_lambda);
  if (!(impact_speed > 0) || !std::isfinite(impact_speed))
    fail("training impact_speed = {} m/s must be positive", impact_speed);
  if (!(free_lambda > 0) || !std::isfinite(free_lambda)) fail("training free_lambda = {} must be positive", free_lambda);
  if (!(inward_lambda >= 1) || !std::isfinite(inward_lambda))
    fail("training inward_lambda = {} must be at least 1 (1: off)", inward_lambda);
  if (!(alpha >= 0) || !std::isfinite(alpha)) fail("training alpha = {} must be >= 0 (0: the radius)", alpha);
  if (batch_size < 1) fail("training batch_size = {} must be at least 1", batch_size);
  if (rollout_steps < 1) fail("training rollout_steps = {} must be at least 1", rollout_steps);
  if (rollout_near_one_step && rollout_steps == 1)
    fail("training rollout_near_one_step needs the multi-step loss (rollout_steps = 1)");
  if (!(ema_decay >= 0 && ema_decay < 1)) fail("training ema_decay = {} must be in [0, 1)", ema_decay);
  if (rollout_steps > 1 && inward_lambda != 1.0)
    fail("training inward_lambda = {} works with the one-step loss only (rollout_steps = {})", inward_lambda,
         rollout_steps);
  if (validation_samples < 0) fail("training validation_samples = {} must be >= 0", validation_samples);
  adam.validate();
}

void set_normalization(ModelConfig& config, const DatasetStatistics& stats, double noise_std) {
  const double s2 = noise_std * noise_std;
  config.features.vel_mean = stats.vel_mean;
  config.features.vel_std = (stats.vel_std.array().square() + s2).sqrt().matrix();
  config.acc_mean = stats.acc_mean;
  config.acc_std = (stats.acc_std.array().square() + s2).sqrt().matrix();
  config.features.acc_scale = config.acc_std;  // the history_accelerations features' scale
}

struct Trainer::Worker {
  RadiusGraphBuilder builder;
  BaselineGraphBuilder baseline_builder;
  Graph graph;
  GnnWorkspace<float> ws;
  std::vector<Positions> history;       // the fluid's
  std::vector<Positions> node_history;  // baseline: fluid, then the active surface particles
  SdfFeatureSampler sdf;  // the model's F and grad F (model/sdf_features.h)
  Eigen::VectorXd F;
  Positions grad_F;
  std::vector<ParticleType> types;
  std::vector<std::int32_t> in_degree;  // free_lambda: edges into each node, its self-edge included
  ad::Mat<float> node, edge, out, d_out;
  std::vector<double> weights;
  Positions truth;         // rollout_near_one_step: a truth frame
  std::vector<char> near;  // per particle: near a solid in the window (rollout_near_one_step; else 0)
};

Trainer::Trainer(Model<float>& model, std::vector<std::shared_ptr<const TrainingScene>> train,
                 std::vector<std::shared_ptr<const TrainingScene>> valid, const TrainingSettings& settings)
    : model_(model),
      train_(std::move(train)),
      valid_(std::move(valid)),
      settings_(settings),
      alpha_(settings.alpha > 0 ? settings.alpha : model.config().features.radius),
      adam_(settings.adam, model.params().size()),
      rng_(settings.seed) {
  settings_.validate();
  if (train_.empty()) fail("training: the training set is empty");
  const int K = model_.config().features.num_velocities;
  const bool baseline = model_.config().features.mode == FeatureMode::kGnsBaseline;
  for (const auto* set : {&train_, &valid_}) {
    for (const auto& s : *set) {
      if (!s) fail("training: a null scene");
      if (s->positions.dims[2] != 3 || s->positions.data.size() != s->positions.dims[0] * s->positions.dims[1] * 3)
        fail("training scene {}: positions are not [frames, particles, 3]", s->name);
      const int need = K + 1 + settings_.rollout_steps;
      if (static_cast<int>(s->positions.dims[0]) < need)
        fail("training scene {}: {} frames, a sample needs {} (num_velocities + 1 + rollout_steps)", s->name,
             s->positions.dims[0], need);
      if (!s->surface) fail("training scene {}: no surface", s->name);
      if (baseline && s->surface_particles.rows() == 0)
        fail("training scene {}: the GNS baseline needs surface particles", s->name);
    }
  }
  const int threads = std::max(1, omp_get_max_threads());
  for (int i = 0; i < threads; ++i) {
    workers_.push_back(std::make_unique<Worker>());
    workers_.back()->sdf = SdfFeatureSampler(model_.config().features.sdf_gradient_stencil);
  }
  if (settings_.ema_decay > 0) ema_ = model_.params().values();
  sample_grads_.assign(static_cast<std::size_t>(settings_.batch_size), model_.params().zeros_like());
  if (!valid_.empty()) {
    std::mt19937_64 vrng(settings_.seed ^ 0x5eedf00dULL);
    for (int i = 0; i < settings_.validation_samples; ++i) valid_samples_.push_back(draw_sample(vrng, valid_, false));
  }
}

Trainer::~Trainer() = default;

Trainer::Worker& Trainer::worker(int i) { return *workers_.at(static_cast<std::size_t>(i)); }

Trainer::Sample Trainer::draw_sample(std::mt19937_64& rng,
                                     const std::vector<std::shared_ptr<const TrainingScene>>& scenes,
                                     bool with_noise) const {
  const int K = model_.config().features.num_velocities;
  Sample s;
  s.scene = uniform_int(rng, 0, static_cast<int>(scenes.size()) - 1);
  const TrainingScene& sc = *scenes[static_cast<std::size_t>(s.scene)];
  s.frame = uniform_int(rng, K, static_cast<int>(sc.positions.dims[0]) - 1 - settings_.rollout_steps);
  if (with_noise && settings_.noise_std > 0) {
    const Eigen::Index n = static_cast<Eigen::Index>(sc.positions.dims[1]);
    const double step_std = settings_.noise_std / std::sqrt(static_cast<double>(K));
    s.noise.assign(static_cast<std::size_t>(K + 1), Positions::Zero(n, 3));
    for (int k = 1; k <= K; ++k) {
      Positions& nk = s.noise[static_cast<std::size_t>(k)];
      const Positions& prev = s.noise[static_cast<std::size_t>(k - 1)];
      // n_k = n_{k-1} + nv_k with nv_k = nv_{k-1} + u_k, u_k the fresh increments; nv_{k-1} is
      // n_{k-1} - n_{k-2}.
      for (Eigen::Index i = 0; i < n; ++i)
        for (int d = 0; d < 3; ++d) nk(i, d) = normal(rng) * step_std;
      if (k >= 2) nk += s.noise[static_cast<std::size_t>(k - 1)] - s.noise[static_cast<std::size_t>(k - 2)];
      nk += prev;
    }
  }
  return s;
}

double Trainer::sample_loss(const TrainingScene& scene, const Sample& sample, ad::ParamBuffer<float>* dL_dparams,
                            float grad_scale, int worker_index) {
  const ModelConfig& cfg = model_.config();
  const int K = cfg.features.num_velocities;
  const bool baseline = cfg.features.mode == FeatureMode::kGnsBaseline;
  const Eigen::Index n = static_cast<Eigen::Index>(scene.positions.dims[1]);
  Worker& w = worker(worker_index);

  fill_history(scene, sample, w);
  const Positions& current = w.history.back();
  w.sdf.sample(*scene.surface, current, w.F, w.grad_F);
  if (baseline) {
    // Nodes: the fluid, then the surface particles within R of it (model/baseline_graph.h).
    w.baseline_builder.build(w.history, scene.surface_particles, cfg.features.radius, w.graph, w.node_history,
                             w.types);
  } else {
    w.builder.build(current, cfg.features.radius, w.graph);
  }
  const Eigen::Index nodes = w.graph.num_nodes;

  FeatureInputs in;
  in.history = baseline ? std::span<const Positions>(w.node_history) : std::span<const Positions>(w.history);
  if (baseline) {
    in.types = w.types;
  } else {
    in.sdf_values = &w.F;
    in.sdf_gradients = &w.grad_F;
  }
  w.node.resize(nodes, model_.features().node_dim());
  w.edge.resize(w.graph.num_edges(), model_.features().edge_dim());
  model_.features().forward<float>(in, w.graph, w.node, w.edge);
  w.out.resize(nodes, 3);
  const ForwardMode mode = dL_dparams ? ForwardMode::kTraining : ForwardMode::kInference;
  model_.gnn().forward(model_.params(), w.node, w.edge, w.graph, w.ws, w.out, mode);

  // Target: the acceleration from the noisy current state to the true next position.
  const Eigen::Vector3d inv_std = cfg.acc_std.cwiseInverse();
  const double inv_count = 1.0 / (3.0 * static_cast<double>(n));
  if (dL_dparams) w.d_out.setZero(nodes, 3);
  double loss = 0;
  const Positions& prev = w.history[static_cast<std::size_t>(K - 1)];
  const double inward_extra = settings_.inward_lambda - 1.0;
  loss_weights(n, w, w.weights);
  for (Eigen::Index i = 0; i < n; ++i) {
    // The true next position shifted by the current position noise (GNS): the target corrects
    // the noisy last velocity and keeps the position offset.
    Eigen::Vector3d next = frame_row(scene.positions, sample.frame + 1, i);
    if (!sample.noise.empty()) next += sample.noise.back().row(i).transpose();
    const Eigen::Vector3d a = next - 2.0 * current.row(i).transpose() + prev.row(i).transpose();
    const Eigen::Vector3d target = (a - cfg.acc_mean).cwiseProduct(inv_std);
    const bool near_surface = w.F[i] <= alpha_;
    const double weight = w.weights[static_cast<std::size_t>(i)];
    Eigen::Vector3d r;
    for (int d = 0; d < 3; ++d) r[d] = static_cast<double>(w.out(i, d)) - target[d];
    // No surface direction (far from the surface, or inward_lambda = 1): the plain weighted loss.
    const Eigen::Vector3d u = near_surface && inward_extra > 0
                                  ? inward_direction(w.grad_F.row(i).transpose(), cfg.acc_std)
                                  : Eigen::Vector3d::Zero();
    Eigen::Vector3d g;
    add_inward_weighted_loss(r, weight, u, inward_extra, inv_count, &loss, dL_dparams ? &g : nullptr);
    if (dL_dparams) w.d_out.row(i) = (static_cast<double>(grad_scale) * g).transpose().cast<float>();
  }
  if (dL_dparams) model_.gnn().backward(model_.params(), w.node, w.edge, w.ws, w.d_out, dL_dparams, nullptr, nullptr);
  return loss;
}

void Trainer::fill_history(const TrainingScene& scene, const Sample& sample, Worker& w) const {
  const int K = model_.config().features.num_velocities;
  const Eigen::Index n = static_cast<Eigen::Index>(scene.positions.dims[1]);
  w.history.resize(static_cast<std::size_t>(K + 1));
  for (int k = 0; k <= K; ++k) {
    Positions& h = w.history[static_cast<std::size_t>(k)];
    h.resize(n, 3);
    const int frame = sample.frame - K + k;
    for (Eigen::Index i = 0; i < n; ++i) h.row(i) = frame_row(scene.positions, frame, i).transpose();
    if (!sample.noise.empty()) h += sample.noise[static_cast<std::size_t>(k)];
  }
}

void Trainer::loss_weights(Eigen::Index n, Worker& w, std::vector<double>& weights) const {
  const ModelConfig& cfg = model_.config();
  const int K = cfg.features.num_velocities;
  const Positions& current = w.history.back();
  const Positions& prev = w.history[static_cast<std::size_t>(K - 1)];
  const double lid_z = cfg.features.container_hi.z();
  const Eigen::Vector3d& lo = cfg.features.container_lo;
  const Eigen::Vector3d& hi = cfg.features.container_hi;
  const double impact_step = settings_.impact_speed * cfg.dt;  // m per frame
  const bool impacts = settings_.impact_lambda != 1.0;
  const bool free_weight = settings_.free_lambda != 1.0;
  if (free_weight) in_degrees(w.graph, w.in_degree);
  weights.resize(static_cast<std::size_t>(n));
  for (Eigen::Index i = 0; i < n; ++i) {
    double weight = w.F[i] <= alpha_ ? settings_.lambda : 1.0;
    if (lid_z - current(i, 2) <= alpha_) weight = std::max(weight, settings_.lid_lambda);
    if (impacts) {
      for (int d = 0; d < 3; ++d) {
        const double v = current(i, d) - prev(i, d);  // m per frame, noisy like the input
        if ((current(i, d) - lo[d] <= alpha_ && -v > impact_step) || (hi[d] - current(i, d) <= alpha_ && v > impact_step))
          weight = std::max(weight, settings_.impact_lambda);
      }
    }
    if (free_weight &&
        touches_nothing(w.in_degree[static_cast<std::size_t>(i)], w.F[i], current.row(i).transpose(), lo, hi, alpha_))
      weight = std::max(weight, settings_.free_lambda);
    weights[static_cast<std::size_t>(i)] = weight;
  }
}

double Trainer::rollout_loss(const TrainingScene& scene, const Sample& sample, int steps,
                             ad::ParamBuffer<float>* dL_dparams, float grad_scale, int worker_index) {
  const ModelConfig& cfg = model_.config();
  const bool baseline = cfg.features.mode == FeatureMode::kGnsBaseline;
  const Eigen::Index n = static_cast<Eigen::Index>(scene.positions.dims[1]);
  if (steps < 1 || sample.frame + steps >= static_cast<int>(scene.positions.dims[0]))
    fail("training scene {}: {} steps from frame {} run past its {} frames", scene.name, steps, sample.frame,
         scene.positions.dims[0]);
  Worker& w = worker(worker_index);
  fill_history(scene, sample, w);
  // The weights read F (and, for free_lambda, the graph) at the current noisy frame.
  w.sdf.sample(*scene.surface, w.history.back(), w.F, w.grad_F);
  if (settings_.free_lambda != 1.0) {
    if (baseline) {
      w.baseline_builder.build(w.history, scene.surface_particles, cfg.features.radius, w.graph, w.node_history,
                               w.types);
    } else {
      w.builder.build(w.history.back(), cfg.features.radius, w.graph);
    }
  }
  loss_weights(n, w, w.weights);

  const Eigen::Vector3d inv_var = cfg.acc_std.cwiseInverse().cwiseAbs2();
  const double inv_count = 1.0 / (3.0 * static_cast<double>(n) * steps);
  // near[i]: the truth brings particle i within alpha of a solid at one of the frames t .. t + S
  // (the weights above have read w.F already).
  w.near.assign(static_cast<std::size_t>(n), 0);
  if (settings_.rollout_near_one_step) {
    w.truth.resize(n, 3);
    for (int s = 0; s <= steps; ++s) {
      for (Eigen::Index i = 0; i < n; ++i) w.truth.row(i) = frame_row(scene.positions, sample.frame + s, i).transpose();
      scene.surface->values(w.truth, w.F);
      for (Eigen::Index i = 0; i < n; ++i)
        if (near_a_solid(w.F[i], w.truth.row(i).transpose(), cfg.features.container_lo, cfg.features.container_hi,
                         alpha_))
          w.near[static_cast<std::size_t>(i)] = 1;
    }
  }
  TrajectoryObjective objective;
  for (int s = 1; s <= steps; ++s) objective.frames.push_back(s);
  objective.evaluate = [&](std::span<const Positions> x, std::span<Positions> dJ_dx) {
    double J = 0;
    for (int s = 1; s <= steps; ++s) {
      const Positions& xs = x[static_cast<std::size_t>(s - 1)];
      Positions& g = dJ_dx[static_cast<std::size_t>(s - 1)];
      for (Eigen::Index i = 0; i < n; ++i) {
        // The true position s frames on, shifted by the current noise (as the one-step target).
        Eigen::Vector3d target = frame_row(scene.positions, sample.frame + s, i);
        if (!sample.noise.empty()) target += sample.noise.back().row(i).transpose();
        const bool one_step = w.near[static_cast<std::size_t>(i)] != 0;
        if (one_step && s > 1) {
          g.row(i).setZero();
          continue;
        }
        const double wi = w.weights[static_cast<std::size_t>(i)] * (one_step ? inv_count * steps : inv_count);
        for (int d = 0; d < 3; ++d) {
          const double r = xs(i, d) - target[d];
          J += wi * inv_var[d] * r * r;
          g(i, d) = static_cast<double>(grad_scale) * 2.0 * wi * inv_var[d] * r;
        }
      }
    }
    return J;
  };
  AdjointOptions options;
  options.rollout.simulator.project = false;  // as the one-step loss: the network's own step
  options.rollout.stop_on_leave = false;      // a particle past a wall still has its loss
  options.weight_gradients = dL_dparams != nullptr;
  const AdjointResult r = adjoint_rollout<float>(model_, scene.surface.get(), {}, w.history, steps, objective, options,
                                                 baseline ? &scene.surface_particles : nullptr);
  if (!r.completed)
    fail("training scene {}, frame {}: the {}-step rollout failed ({})", scene.name, sample.frame, steps,
         r.status.describe());
  if (dL_dparams) dL_dparams->values() += r.dJ_dweights.cast<float>();
  return r.J;
}

std::uint64_t parameter_fingerprint(const Model<float>& model) {
  const auto& w = model.params().values();
  return cluster::fingerprint(w.data(), static_cast<std::size_t>(w.size()) * sizeof(float));
}

double Trainer::step() {
  using clock = std::chrono::steady_clock;
  const auto t0 = clock::now();
  const int b = settings_.batch_size;
  std::vector<Sample> batch;
  batch.reserve(static_cast<std::size_t>(b));
  for (int i = 0; i < b; ++i) batch.push_back(draw_sample(rng_, train_, true));
  // Under MPI every rank draws the whole batch (the same random numbers) and computes the samples
  // it owns (i mod ranks); each sample's gradient and loss are then broadcast from its owner, so
  // every rank sums the same B gradients in sample order: the parameters equal one process's bit
  // for bit, whatever the number of ranks.
  std::vector<int> mine;
  for (int i = 0; i < b; ++i)
    if (cluster::owns(static_cast<std::size_t>(i))) mine.push_back(i);
  std::vector<double> losses(static_cast<std::size_t>(b), 0.0);
  std::exception_ptr error;
  const float scale = 1.0f / static_cast<float>(b);
  const int n_mine = static_cast<int>(mine.size());
#pragma omp parallel for schedule(dynamic, 1) if (n_mine > 1)
  for (int m = 0; m < n_mine; ++m) {
    const int i = mine[static_cast<std::size_t>(m)];
    try {
      auto& g = sample_grads_[static_cast<std::size_t>(i)];
      g.values().setZero();
      const Sample& s = batch[static_cast<std::size_t>(i)];
      const TrainingScene& scene = *train_[static_cast<std::size_t>(s.scene)];
      losses[static_cast<std::size_t>(i)] =
          settings_.rollout_steps == 1
              ? sample_loss(scene, s, &g, scale, omp_get_thread_num())
              : rollout_loss(scene, s, settings_.rollout_steps, &g, scale, omp_get_thread_num());
    } catch (...) {
#pragma omp critical(surfsup_trainer_error)
      if (!error) error = std::current_exception();
    }
  }
  if (error) std::rethrow_exception(error);
  auto tc = clock::now();
  if (cluster::size() > 1) {
    // The barrier separates waiting for the slowest rank (its samples' graphs are larger) from
    // the transfer itself.
    cluster::barrier();
    const auto tb = clock::now();
    wait_seconds_ += std::chrono::duration<double>(tb - tc).count();
    tc = tb;
    const auto ranks = static_cast<std::size_t>(cluster::size());
    for (int i = 0; i < b; ++i) {
      auto g = sample_grads_[static_cast<std::size_t>(i)].values();  // a Map onto the buffer
      const int owner = static_cast<int>(static_cast<std::size_t>(i) % ranks);
      cluster::broadcast(std::span<float>(g.data(), static_cast<std::size_t>(g.size())), owner);
      cluster::broadcast(std::span<double>(&losses[static_cast<std::size_t>(i)], 1), owner);
    }
  }
  comm_seconds_ += std::chrono::duration<double>(clock::now() - tc).count();
  // Sum in sample order: the result does not depend on which thread (or rank) ran which sample.
  auto& total = sample_grads_[0];
  for (int i = 1; i < b; ++i) total.values() += sample_grads_[static_cast<std::size_t>(i)].values();
  double loss = 0;
  for (double l : losses) loss += l;
  loss /= b;
  if (!std::isfinite(loss) || !total.values().allFinite())
    fail("training step {}: the loss or its gradient is not finite (loss {})", adam_.steps(), loss);
  last_grad_norm_ = adam_.step(model_.params().values(), total.values());
  if (ema_.size() > 0) {
    const float d = static_cast<float>(settings_.ema_decay);
    ema_ = d * ema_ + (1.0f - d) * model_.params().values();
  }
  if (cluster::size() > 1) {
    const auto tf = clock::now();
    if (!cluster::all_equal(parameter_fingerprint(model_)))
      fail("training step {}: the MPI ranks hold different parameters after the update", adam_.steps());
    comm_seconds_ += std::chrono::duration<double>(clock::now() - tf).count();
  }
  step_seconds_ += std::chrono::duration<double>(clock::now() - t0).count();
  return loss;
}

double Trainer::validation_loss() {
  if (valid_samples_.empty()) return std::numeric_limits<double>::quiet_NaN();
  const int n = static_cast<int>(valid_samples_.size());
  std::vector<double> losses(static_cast<std::size_t>(n), 0.0);
  std::exception_ptr error;
#pragma omp parallel for schedule(dynamic, 1)
  for (int i = 0; i < n; ++i) {
    if (!cluster::owns(static_cast<std::size_t>(i))) continue;  // under MPI: this rank's share
    try {
      const Sample& s = valid_samples_[static_cast<std::size_t>(i)];
      losses[static_cast<std::size_t>(i)] =
          sample_loss(*valid_[static_cast<std::size_t>(s.scene)], s, nullptr, 1.0f, omp_get_thread_num());
    } catch (...) {
#pragma omp critical(surfsup_trainer_error)
      if (!error) error = std::current_exception();
    }
  }
  if (error) std::rethrow_exception(error);
  if (cluster::size() > 1)
    for (int i = 0; i < n; ++i)
      cluster::broadcast(std::span<double>(&losses[static_cast<std::size_t>(i)], 1),
                         static_cast<int>(static_cast<std::size_t>(i) % static_cast<std::size_t>(cluster::size())));
  double sum = 0;
  for (double l : losses) sum += l;
  return sum / n;
}

void Trainer::save_state(TrainingState& state) const {
  state.step = adam_.steps();
  state.seed = settings_.seed;
  std::ostringstream out;
  out << rng_;
  state.rng = out.str();
  state.adam_m = adam_.m();
  state.adam_v = adam_.v();
  state.ema = ema_;
}

void Trainer::restore_state(const TrainingState& state) {
  if (state.seed != settings_.seed)
    fail("resume: the checkpoint was trained with seed {}, the recipe says {}", state.seed, settings_.seed);
  std::istringstream in(state.rng);
  in >> rng_;
  if (in.fail()) fail("resume: the checkpoint's random-number state is unreadable");
  if (settings_.ema_decay > 0) {
    if (state.ema.size() > 0 && state.ema.size() != model_.params().size())
      fail("resume: the checkpoint's weight average has {} values for {} parameters", state.ema.size(),
           model_.params().size());
    ema_ = state.ema.size() > 0 ? state.ema : Eigen::VectorXf(model_.params().values());
  }
  if (state.adam_m.size() == 0 && state.step == 0) return;
  adam_.restore(state.step, state.adam_m, state.adam_v);
}

}  // namespace surfsup::model
