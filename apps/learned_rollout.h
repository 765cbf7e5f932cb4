#pragma once
// Learned rollouts from the CLI's inputs (trajectory files, scene files) and their comparison
// with the ground truth: shared by `surfsup rollout` and `surfsup evaluate`.
#include <optional>
#include <string>

#include "model/free_fall_window.h"
#include "model/free_flight.h"
#include "model/metrics.h"
#include "model/model.h"
#include "model/rollout.h"
#include "sdf/sdf.h"
#include "sph/scene.h"
#include "sph/trajectory.h"

namespace surfsup::apps {

inline constexpr int kMinFreeFallFrames = 10;

struct LearnedRollout {
  model::RolloutResult result;      // frames[0] = the last history frame
  int first_frame = 0;              // frame index of result.frames[0] in the output trajectory
  std::vector<model::Positions> history;  // the initial history (num_velocities + 1 frames)
  sdf::SdfPtr surface;              // may be null
  std::optional<model::RolloutMetrics> metrics;  // against the ground truth, when known
  model::FreeFlightStats free_flight;              // of the predicted frames (radius: the model's R)
  std::optional<model::FreeFlightStats> truth_free_flight;  // of the true frames compared, when known
  // Over the truth's free-fall window (model/free_fall_window.h, radius the model's R), when the
  // truth is known, the window holds at least kMinFreeFallFrames frames and the rollout ran through it.
  std::optional<model::FreeFallStats> free_fall;
  double mean_step_seconds = 0.0;
  double mean_nodes = 0.0, mean_edges = 0.0;
  std::int64_t max_edges = 0;  // the largest graph of any step
};

// Frame f of a [frames, N, 3] position tensor (a trajectory's positions) as an N x 3 matrix.
model::Positions frame_of(const io::Tensor3f& positions, int f);

// Errors unless the model was trained for this frame spacing, particle radius and container.
void check_model_matches(const model::ModelConfig& config, double dt, double particle_radius,
                         const Eigen::Vector3d& container_lo, const Eigen::Vector3d& container_hi,
                         const std::string& what);

// The same weights with the container of the wall features (and of the baseline's surface
// sampling and the leave check) set to [lo, hi], and, if surface_particles > 0, that many baseline
// surface particles: a model runs in a box it was not trained in. Sound because every wall feature
// saturates at R (model/features.h): a particle farther than R from the walls sees no wall, in any box.
model::Model<float> hosted_in_container(const model::Model<float>& model, const Eigen::Vector3d& lo,
                                        const Eigen::Vector3d& hi, int surface_particles);

// From the first num_velocities + 1 frames of `truth`, `steps` steps (-1: to the trajectory's
// end); metrics compare every predicted frame with the true one (alpha = the model's R).
LearnedRollout rollout_from_trajectory(const model::Model<float>& model, const sph::Trajectory& truth, int steps,
                                       const model::RolloutOptions& options);
// From a scene's initial state (its velocities held constant over the history), `steps` steps
// (-1: the scene's duration).
LearnedRollout rollout_from_scene(const model::Model<float>& model, const sph::Scene& scene, int steps,
                                  const model::RolloutOptions& options);

// The rollout as a trajectory file (same layout as the SPH output): the history frames and then
// the predicted ones; per-frame SPH diagnostics are zero. The container and surface are recorded.
sph::Trajectory to_trajectory(const LearnedRollout& r, const model::ModelConfig& config, const std::string& solver,
                              const Eigen::Vector3d& container_lo, const Eigen::Vector3d& container_hi);

}  // namespace surfsup::apps
