#include "apps/learned_rollout.h"

#include <algorithm>
#include <cmath>

#include "apps/training_data.h"
#include "core/error.h"
#include "sdf/surface_toml.h"

namespace surfsup::apps {

model::Positions frame_of(const io::Tensor3f& x, int f) {
  const auto n = static_cast<Eigen::Index>(x.dims[1]);
  model::Positions p(n, 3);
  const float* src = x.data.data() + static_cast<std::size_t>(f) * x.dims[1] * 3;
  for (Eigen::Index i = 0; i < n; ++i)
    for (int d = 0; d < 3; ++d) p(i, d) = src[i * 3 + d];
  return p;
}

namespace {

bool close(double a, double b) { return std::abs(a - b) <= 1e-9 * std::max(std::abs(a), std::abs(b)); }

void summarize(LearnedRollout& r) {
  const auto& s = r.result.steps;
  if (s.empty()) return;
  for (const auto& st : s) {
    r.mean_step_seconds += st.seconds;
    r.mean_nodes += static_cast<double>(st.nodes);
    r.mean_edges += static_cast<double>(st.edges);
    r.max_edges = std::max<std::int64_t>(r.max_edges, st.edges);
  }
  const double n = static_cast<double>(s.size());
  r.mean_step_seconds /= n;
  r.mean_nodes /= n;
  r.mean_edges /= n;
}

// Free fall over `count` consecutive frames, frame(i) the i-th (model/free_flight.h).
template <class FrameAt>
model::FreeFlightStats free_flight_of(int count, FrameAt frame, const sdf::Sdf* surface, const model::ModelConfig& c,
                                      const Eigen::Vector3d& lo, const Eigen::Vector3d& hi,
                                      const Eigen::Vector3d& gravity) {
  model::FreeFlightAccumulator acc(surface, lo, hi, c.features.radius, gravity * (c.dt * c.dt));
  for (int i = 0; i < count; ++i) acc.add_frame(frame(i));
  return acc.result();
}

// Free fall of the predicted frames.
model::FreeFlightStats predicted_free_flight(const LearnedRollout& r, const model::ModelConfig& c,
                                             const Eigen::Vector3d& lo, const Eigen::Vector3d& hi,
                                             const Eigen::Vector3d& gravity) {
  const auto& f = r.result.frames;
  return free_flight_of(
      static_cast<int>(f.size()), [&](int i) -> const model::Positions& { return f[static_cast<std::size_t>(i)]; },
      r.surface.get(), c, lo, hi, gravity);
}

// Baseline surface particles of a surface within the model's container.
std::optional<model::Positions> baseline_particles(const model::Model<float>& m, const sdf::Sdf* surface) {
  if (m.config().features.mode != model::FeatureMode::kGnsBaseline) return std::nullopt;
  if (!surface) fail("the GNS baseline needs a surface to sample its particles from");
  return sample_surface_particles(*surface, m.config().features.container_lo, m.config().features.container_hi,
                                  m.config().surface_particles, 1);
}

}  // namespace

void check_model_matches(const model::ModelConfig& c, double dt, double particle_radius,
                         const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, const std::string& what) {
  if (!close(c.dt, dt)) fail("{}: frame spacing dt = {} s, but the model was trained with dt = {} s", what, dt, c.dt);
  if (!close(c.particle_radius, particle_radius))
    fail("{}: particle radius {} m, but the model was trained with {} m", what, particle_radius, c.particle_radius);
  if (c.features.wall_features && (!lo.isApprox(c.features.container_lo, 1e-9) || !hi.isApprox(c.features.container_hi, 1e-9)))
    fail("{}: container [{}, {}, {}] - [{}, {}, {}], but the model's wall features assume [{}, {}, {}] - [{}, {}, {}]",
         what, lo[0], lo[1], lo[2], hi[0], hi[1], hi[2], c.features.container_lo[0], c.features.container_lo[1],
         c.features.container_lo[2], c.features.container_hi[0], c.features.container_hi[1], c.features.container_hi[2]);
}

model::Model<float> hosted_in_container(const model::Model<float>& model, const Eigen::Vector3d& lo,
                                        const Eigen::Vector3d& hi, int surface_particles) {
  model::ModelConfig c = model.config();
  c.features.container_lo = lo;
  c.features.container_hi = hi;
  if (surface_particles > 0) c.surface_particles = surface_particles;
  model::Model<float> out(c);
  out.params() = model.params();
  return out;
}

LearnedRollout rollout_from_trajectory(const model::Model<float>& m, const sph::Trajectory& truth, int steps,
                                       const model::RolloutOptions& options) {
  const int K = m.config().features.num_velocities;
  const int frames = truth.num_frames();
  if (frames < K + 2) fail("the trajectory has {} frames; a rollout needs at least {}", frames, K + 2);
  const int max_steps = frames - 1 - K;
  if (steps < 0) steps = max_steps;
  LearnedRollout r;
  r.surface = truth.surface();
  for (int k = 0; k <= K; ++k) r.history.push_back(frame_of(truth.positions, k));
  r.first_frame = K;
  const auto particles = baseline_particles(m, r.surface.get());
  r.result = model::rollout<float>(m, r.surface.get(), r.history, steps, options, particles ? &*particles : nullptr);
  const int compared = std::min(r.result.steps_run(), max_steps);
  model::MetricsAccumulator acc(r.surface.get(), m.config().features.radius);
  for (int t = 1; t <= compared; ++t) acc.add_frame(r.result.frames[static_cast<std::size_t>(t)], frame_of(truth.positions, K + t));
  if (compared > 0) r.metrics = acc.result();
  r.free_flight = predicted_free_flight(r, m.config(), truth.container_min, truth.container_max, truth.settings.gravity);
  r.truth_free_flight = free_flight_of(
      compared + 1, [&](int i) { return frame_of(truth.positions, K + i); }, r.surface.get(), m.config(),
      truth.container_min, truth.container_max, truth.settings.gravity);
  std::vector<model::Positions> true_frames;
  for (int t = 0; t <= max_steps; ++t) true_frames.push_back(frame_of(truth.positions, K + t));
  int last = model::free_fall_window_end(true_frames, r.surface.get(), truth.container_min, truth.container_max,
                                         m.config().features.radius);
  // A rollout asked for fewer steps than the window holds is measured over the steps it ran; one that
  // stopped early (diverged) is not measured at all.
  if (r.result.status.ok()) last = std::min(last, r.result.steps_run());
  if (last >= kMinFreeFallFrames && last <= r.result.steps_run())
    r.free_fall = model::free_fall_stats(r.result.frames, true_frames, last, truth.settings.gravity * (m.config().dt * m.config().dt));
  summarize(r);
  return r;
}

LearnedRollout rollout_from_scene(const model::Model<float>& m, const sph::Scene& scene, int steps,
                                  const model::RolloutOptions& options) {
  model::Positions x, v;
  scene.initial_state(x, v);
  if (steps < 0) steps = scene.num_frames();
  LearnedRollout r;
  r.surface = scene.surface_union();
  r.history = model::history_from_velocity(x, v * m.config().dt, m.config().features.num_velocities);
  r.first_frame = 0;
  const auto particles = baseline_particles(m, r.surface.get());
  r.result = model::rollout<float>(m, r.surface.get(), r.history, steps, options, particles ? &*particles : nullptr);
  r.free_flight = predicted_free_flight(r, m.config(), scene.container.lo, scene.container.hi, scene.settings.gravity);
  summarize(r);
  return r;
}

sph::Trajectory to_trajectory(const LearnedRollout& r, const model::ModelConfig& config, const std::string& solver,
                              const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
  sph::Trajectory t;
  std::vector<const model::Positions*> frames;
  for (int k = 0; k < r.first_frame; ++k) frames.push_back(&r.history[static_cast<std::size_t>(k)]);
  for (const auto& f : r.result.frames) frames.push_back(&f);
  const std::size_t n = frames.empty() ? 0 : static_cast<std::size_t>(frames.front()->rows());
  t.positions.dims = {frames.size(), n, 3};
  t.positions.data.reserve(frames.size() * n * 3);
  for (const auto* f : frames)
    for (Eigen::Index i = 0; i < f->rows(); ++i)
      for (int d = 0; d < 3; ++d) t.positions.data.push_back(static_cast<float>((*f)(i, d)));
  const std::size_t count = frames.size();
  for (std::size_t k = 0; k < count; ++k) t.times.push_back(static_cast<double>(k) * config.dt);
  t.avg_density_error.assign(count, 0.0);
  t.max_density_error.assign(count, 0.0);
  t.steps.assign(count, 0);
  t.pressure_iterations.assign(count, 0);
  t.divergence_iterations.assign(count, 0);
  t.pushed_out.assign(count, 0);
  if (r.surface) {
    t.surface_toml = sdf::surface_to_toml(*r.surface);
    t.num_surfaces = 1;
  }
  t.settings.frame_dt = config.dt;
  t.settings.particle_radius = config.particle_radius;
  t.container_min = lo;
  t.container_max = hi;
  t.status = r.result.status.ok() ? "ok" : r.result.status.describe();
  t.solver = solver;
  return t;
}

}  // namespace surfsup::apps
