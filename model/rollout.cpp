#include "model/rollout.h"

#include <chrono>
#include <cmath>

#include <fmt/format.h>

#include "core/error.h"
#include "model/serial_gemm.h"

namespace surfsup::model {

std::string_view to_string(RolloutStatusCode code) {
  switch (code) {
    case RolloutStatusCode::kOk: return "ok";
    case RolloutStatusCode::kNonFinite: return "non_finite";
    case RolloutStatusCode::kLeftContainer: return "left_container";
  }
  fail("to_string: RolloutStatusCode value {} out of range", static_cast<int>(code));
}

std::string RolloutStatus::describe() const {
  if (ok()) return "ok";
  if (code == RolloutStatusCode::kLeftContainer) {
    return fmt::format("{} at step {} (particle {}, at ({:.4g}, {:.4g}, {:.4g}) m)", to_string(code), step, particle,
                       position[0], position[1], position[2]);
  }
  return fmt::format("{} at step {} (particle {})", to_string(code), step, particle);
}

std::vector<Positions> history_from_velocity(const Positions& positions, const Positions& velocities,
                                             int num_velocities) {
  if (num_velocities < 1) fail("history_from_velocity: num_velocities {} must be at least 1", num_velocities);
  if (velocities.rows() != positions.rows()) {
    fail("history_from_velocity: {} velocities for {} positions", velocities.rows(), positions.rows());
  }
  std::vector<Positions> history;
  history.reserve(static_cast<std::size_t>(num_velocities) + 1);
  for (int k = 0; k <= num_velocities; ++k) history.push_back(positions - static_cast<double>(num_velocities - k) * velocities);
  return history;
}

RolloutStatus check_frame(const FeatureConfig& features, const Positions& frame, const RolloutOptions& options) {
  RolloutStatus s;
  const Eigen::Index n = frame.rows();
  for (Eigen::Index i = 0; i < n; ++i) {
    if (!frame.row(i).allFinite()) {
      s.code = RolloutStatusCode::kNonFinite;
      s.particle = i;
      return s;
    }
  }
  if (!features.wall_features) return s;
  const Eigen::RowVector3d lo = features.container_lo.transpose().array() - options.leave_margin;
  const Eigen::RowVector3d hi = features.container_hi.transpose().array() + options.leave_margin;
  for (Eigen::Index i = 0; i < n; ++i) {
    if ((frame.row(i).array() < lo.array()).any() || (frame.row(i).array() > hi.array()).any()) {
      s.code = RolloutStatusCode::kLeftContainer;
      s.particle = i;
      s.position = frame.row(i).transpose();
      return s;
    }
  }
  return s;
}

template <class T>
RolloutResult rollout(Simulator<T>& sim, std::span<const Positions> history, int num_steps,
                      const RolloutOptions& options) {
  if (num_steps < 0) fail("rollout: num_steps {} must not be negative", num_steps);
  if (history.size() != static_cast<std::size_t>(sim.history_length())) {
    fail("rollout: history has {} frames, expected {}", history.size(), sim.history_length());
  }
  for (const Positions& h : history) {
    if (!h.allFinite()) fail("rollout: the initial history holds a non-finite position");
  }
  const FeatureConfig& features = sim.model().config().features;
  const SerialEigenGemm serial_gemm;  // model/serial_gemm.h: faster on small graphs, thread-count independent
  RolloutResult r;
  r.frames.reserve(static_cast<std::size_t>(num_steps) + 1);
  r.steps.reserve(static_cast<std::size_t>(num_steps));
  r.frames.push_back(history.back());
  std::vector<Positions> window(history.begin(), history.end());
  Positions next;
  for (int t = 1; t <= num_steps; ++t) {
    const auto start = std::chrono::steady_clock::now();
    sim.step(window, next);
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    r.steps.push_back({seconds, sim.last_counts().nodes, sim.last_counts().edges});
    r.frames.push_back(next);
    RolloutStatus s = check_frame(features, next, options);
    if (!s.ok()) {
      s.step = t;
      if (r.status.ok()) r.status = s;
      if (s.code == RolloutStatusCode::kNonFinite || options.stop_on_leave) break;
    }
    // Slide the window: the oldest frame's buffer becomes the next output's.
    std::rotate(window.begin(), window.begin() + 1, window.end());
    window.back().swap(next);
  }
  return r;
}

template <class T>
RolloutResult rollout(const Model<T>& model, const sdf::Sdf* surface, std::span<const Positions> history,
                      int num_steps, const RolloutOptions& options, const Positions* surface_particles) {
  Simulator<T> sim(model, surface, surface_particles, options.simulator);
  return rollout(sim, history, num_steps, options);
}

#define SURFSUP_ROLLOUT_INSTANTIATE(T)                                                                    \
  template RolloutResult rollout<T>(Simulator<T>&, std::span<const Positions>, int, const RolloutOptions&); \
  template RolloutResult rollout<T>(const Model<T>&, const sdf::Sdf*, std::span<const Positions>, int,      \
                                    const RolloutOptions&, const Positions*);
SURFSUP_ROLLOUT_INSTANTIATE(float)
SURFSUP_ROLLOUT_INSTANTIATE(double)
#undef SURFSUP_ROLLOUT_INSTANTIATE

}  // namespace surfsup::model
