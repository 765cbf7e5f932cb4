#include "model/adjoint_rollout.h"

#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <optional>
#include <set>

#include "core/error.h"
#include "model/serial_gemm.h"

namespace surfsup::model {
namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point start) { return std::chrono::duration<double>(Clock::now() - start).count(); }

std::size_t frame_bytes(const Positions& p) { return static_cast<std::size_t>(p.size()) * sizeof(double); }

// Which frames j in [-K, T] the forward keeps: those of the windows [s - K, s] that the segments
// s = 0, k, 2k, .. < T start from.
struct CheckpointPlan {
  int K = 0, T = 0, k = 1;
  bool stored(int j) const {
    const int s = j <= 0 ? 0 : (j + k - 1) / k * k;  // the first segment start at or after j
    return s < T && s - j <= K;
  }
};

}  // namespace

std::vector<int> param_indices(const sdf::Sdf& surface, const std::vector<std::string>& names) {
  std::vector<int> which;
  which.reserve(names.size());
  for (const std::string& name : names) which.push_back(surface.param_index(name));
  return which;
}

template <class T>
AdjointResult adjoint_rollout(const Model<T>& model, const sdf::Sdf* surface, const std::vector<int>& which,
                              std::span<const Positions> history, int num_steps, const TrajectoryObjective& objective,
                              const AdjointOptions& options, const Positions* surface_particles) {
  const int K = model.config().features.num_velocities;
  const int last_frame = num_steps;  // frames 0 .. T
  if (num_steps < 1) fail("adjoint_rollout: num_steps {} must be at least 1", num_steps);
  if (options.checkpoint_every < 1) fail("adjoint_rollout: checkpoint_every {} must be at least 1", options.checkpoint_every);
  if (!(options.damping >= 0.0 && options.damping <= 1.0)) {
    fail("adjoint_rollout: damping {} must lie in [0, 1]", options.damping);
  }
  if (history.size() != static_cast<std::size_t>(K) + 1) {
    fail("adjoint_rollout: history has {} frames, expected {}", history.size(), K + 1);
  }
  const Eigen::Index n = history.back().rows();
  for (const Positions& h : history) {
    if (h.rows() != n) fail("adjoint_rollout: history frames have {} and {} rows", h.rows(), n);
    if (!h.allFinite()) fail("adjoint_rollout: the initial history holds a non-finite position");
  }
  if (!which.empty()) {
    if (!surface) fail("adjoint_rollout: parameter gradients asked for without a surface");
    if (std::set<int>(which.begin(), which.end()).size() != which.size()) {
      fail("adjoint_rollout: `which` holds a parameter index twice");
    }
    for (const int w : which) {
      if (w < 0 || w >= surface->num_params()) {
        fail("adjoint_rollout: parameter index {} outside [0, {})", w, surface->num_params());
      }
    }
  }
  if (!objective.evaluate) fail("adjoint_rollout: the objective has no evaluate function");
  // Where each frame's objective gradient sits (-1: not read).
  std::vector<int> objective_slot(static_cast<std::size_t>(last_frame) + 1, -1);
  for (std::size_t i = 0; i < objective.frames.size(); ++i) {
    const int f = objective.frames[i];
    if (f < 0 || f > last_frame) fail("adjoint_rollout: objective frame {} outside [0, {}]", f, last_frame);
    int& slot = objective_slot[static_cast<std::size_t>(f)];
    if (slot >= 0) fail("adjoint_rollout: objective frame {} listed twice", f);
    slot = static_cast<int>(i);
  }

  const SerialEigenGemm serial_gemm;
  AdjointResult result;
  result.which = which;
  Simulator<T> sim(model, surface, surface_particles, options.rollout.simulator);
  const CheckpointPlan plan{K, num_steps, options.checkpoint_every};
  const auto slot_of = [K](int j) { return static_cast<std::size_t>(j + K); };

  // ---- forward: frames -K .. T, keeping the planned ones and the objective's ----
  const Clock::time_point forward_start = Clock::now();
  std::vector<Positions> store(static_cast<std::size_t>(num_steps + K) + 1);  // frame j at j + K; empty if not kept
  std::vector<Positions> objective_frames(objective.frames.size());
  std::size_t bytes = 0;
  const auto keep = [&](int j, const Positions& x) {
    if (plan.stored(j)) {
      store[slot_of(j)] = x;
      bytes += frame_bytes(x);
    }
    if (j >= 0 && objective_slot[static_cast<std::size_t>(j)] >= 0) {
      objective_frames[static_cast<std::size_t>(objective_slot[static_cast<std::size_t>(j)])] = x;
      bytes += frame_bytes(x);
    }
  };
  for (int k = 0; k <= K; ++k) keep(k - K, history[static_cast<std::size_t>(k)]);
  std::vector<Positions> window(history.begin(), history.end());
  Positions next;
  for (int t = 0; t < num_steps; ++t) {
    sim.step(window, next);
    RolloutStatus s = check_frame(model.config().features, next, options.rollout);
    if (!s.ok()) {
      s.step = t + 1;
      if (result.status.ok()) result.status = s;
      if (s.code == RolloutStatusCode::kNonFinite || options.rollout.stop_on_leave) {
        result.forward_seconds = seconds_since(forward_start);
        return result;
      }
    }
    keep(t + 1, next);
    std::rotate(window.begin(), window.begin() + 1, window.end());
    window.back().swap(next);
  }
  window.clear();
  next.resize(0, 3);
  result.completed = true;

  std::vector<Positions> dJ_dframes(objective.frames.size(), Positions::Zero(n, 3));
  result.J = objective.evaluate(objective_frames, dJ_dframes);
  for (std::size_t i = 0; i < dJ_dframes.size(); ++i) {
    if (dJ_dframes[i].rows() != n) {
      fail("adjoint_rollout: the objective's gradient of frame {} has {} rows, expected {}", objective.frames[i],
           dJ_dframes[i].rows(), n);
    }
  }
  objective_frames.clear();  // no longer needed; `bytes` now counts dJ_dframes, of the same size
  result.forward_seconds = seconds_since(forward_start);
  if (options.after_forward) options.after_forward();

  // ---- reverse: segments [s, e) from the last; lambda[i] = dJ/dx_{t-K+i}, i = 0 .. K+1 ----
  const Clock::time_point backward_start = Clock::now();
  const auto init_adjoint = [&](int j, Positions& lam) {
    const int slot = j >= 0 ? objective_slot[static_cast<std::size_t>(j)] : -1;
    if (slot >= 0) {
      lam = dJ_dframes[static_cast<std::size_t>(slot)];
    } else {
      lam.setZero(n, 3);
    }
  };
  std::vector<Positions> lambda(static_cast<std::size_t>(K) + 2);
  for (int i = 0; i <= K + 1; ++i) init_adjoint(num_steps - 1 - K + i, lambda[static_cast<std::size_t>(i)]);
  const std::size_t lambda_bytes = lambda.size() * static_cast<std::size_t>(n) * 3 * sizeof(double);
  result.dJ_dtheta.setZero(static_cast<Eigen::Index>(which.size()));
  Eigen::VectorXd* dJ_dtheta = which.empty() ? nullptr : &result.dJ_dtheta;
  std::optional<ad::ParamBuffer<T>> dJ_dweights;
  if (options.weight_gradients) dJ_dweights.emplace(model.params().zeros_like());

  // Damped: step_vjp adds a step's share into `carried`; the share for frame t - K + i, which is
  // K + 1 - i frames before the step's output t + 1, is scaled by damping^(K + 1 - i) into lambda,
  // so a path's weight is damping to the number of frames it spans (see damping).
  const bool damped = options.damping != 1.0;
  std::vector<Positions> carried(damped ? static_cast<std::size_t>(K) + 1 : 0);
  std::vector<double> gap_weight(carried.size());
  for (std::size_t i = 0; i < gap_weight.size(); ++i) gap_weight[i] = std::pow(options.damping, K + 1 - static_cast<int>(i));
  const std::size_t carried_bytes = carried.size() * static_cast<std::size_t>(n) * 3 * sizeof(double);
  const int k = options.checkpoint_every;
  std::vector<Positions> segment(static_cast<std::size_t>(K + k));  // frames s - K .. e - 1
  std::size_t peak = bytes;
  for (int s = (num_steps - 1) / k * k; s >= 0; s -= k) {
    const int e = std::min(s + k, num_steps);
    std::size_t segment_bytes = 0;
    for (int j = s - K; j <= s; ++j) {
      segment[static_cast<std::size_t>(j - s + K)] = store[slot_of(j)];
      segment_bytes += frame_bytes(store[slot_of(j)]);
    }
    for (int t = s; t < e - 1; ++t) {
      const std::span<const Positions> h(segment.data() + (t - s), static_cast<std::size_t>(K) + 1);
      sim.step(h, segment[static_cast<std::size_t>(t + 1 - s + K)]);
      segment_bytes += frame_bytes(segment[static_cast<std::size_t>(t + 1 - s + K)]);
    }
    peak = std::max(peak, bytes + segment_bytes + lambda_bytes + carried_bytes);
    for (int t = e - 1; t >= s; --t) {
      const std::span<const Positions> h(segment.data() + (t - s), static_cast<std::size_t>(K) + 1);
      if (damped) {
        for (Positions& c : carried) c.setZero(n, 3);
        sim.step_vjp(h, lambda[static_cast<std::size_t>(K) + 1], carried, dJ_dtheta, which,
                     dJ_dweights ? &*dJ_dweights : nullptr);
        if (options.damping > 0.0)  // (at 0 every gap weight is 0: nothing is carried back)
          for (std::size_t i = 0; i < carried.size(); ++i) lambda[i] += gap_weight[i] * carried[i];
      } else {
        sim.step_vjp(h, lambda[static_cast<std::size_t>(K) + 1],
                     std::span<Positions>(lambda.data(), static_cast<std::size_t>(K) + 1), dJ_dtheta, which,
                     dJ_dweights ? &*dJ_dweights : nullptr);
      }
      if (t == 0) break;
      // lambda_{t+1} is spent; its buffer becomes lambda_{t-K-1} at the front.
      std::rotate(lambda.begin(), lambda.end() - 1, lambda.end());
      init_adjoint(t - K - 1, lambda.front());
    }
    // Stored frames that no earlier segment reads (their windows end at s - k or before) are dropped.
    for (int j = s - k + 1; s > 0 && j <= s; ++j) {
      Positions& f = store[slot_of(j)];
      bytes -= frame_bytes(f);
      f.resize(0, 3);
    }
  }
  result.dJ_dhistory.assign(lambda.begin(), lambda.begin() + K + 1);
  if (dJ_dweights) result.dJ_dweights = dJ_dweights->values().template cast<double>();
  result.backward_seconds = seconds_since(backward_start);
  result.stored_bytes = peak;
  result.workspace_bytes = sim.workspace_bytes();
  return result;
}

template <class T>
AdjointResult adjoint_rollout_from_velocity(const Model<T>& model, const sdf::Sdf* surface,
                                            const std::vector<int>& which, const Positions& positions,
                                            const Positions& velocities, int num_steps,
                                            const TrajectoryObjective& objective, const AdjointOptions& options,
                                            const Positions* surface_particles) {
  const int K = model.config().features.num_velocities;
  const std::vector<Positions> history = history_from_velocity(positions, velocities, K);
  AdjointResult r = adjoint_rollout(model, surface, which, history, num_steps, objective, options, surface_particles);
  if (!r.completed) return r;
  r.dJ_dpositions.setZero(positions.rows(), 3);
  r.dJ_dvelocities.setZero(positions.rows(), 3);
  for (int k = 0; k <= K; ++k) {
    const Positions& g = r.dJ_dhistory[static_cast<std::size_t>(k)];
    r.dJ_dpositions += g;
    r.dJ_dvelocities -= static_cast<double>(K - k) * g;
  }
  return r;
}

#define SURFSUP_ADJOINT_INSTANTIATE(T)                                                                       \
  template AdjointResult adjoint_rollout<T>(const Model<T>&, const sdf::Sdf*, const std::vector<int>&,       \
                                            std::span<const Positions>, int, const TrajectoryObjective&,     \
                                            const AdjointOptions&, const Positions*);                        \
  template AdjointResult adjoint_rollout_from_velocity<T>(const Model<T>&, const sdf::Sdf*,                  \
                                                          const std::vector<int>&, const Positions&,         \
                                                          const Positions&, int, const TrajectoryObjective&, \
                                                          const AdjointOptions&, const Positions*);
SURFSUP_ADJOINT_INSTANTIATE(float)
SURFSUP_ADJOINT_INSTANTIATE(double)
#undef SURFSUP_ADJOINT_INSTANTIATE

}  // namespace surfsup::model
