#pragma once
// How a model falls, one step against its rollout (issue "Learned simulator v2", item 3;
// results/models/README.md, "Why the rollout's fall swings"). Over a trajectory's free-fall window
// (model/free_fall_window.h), in units of g, the centre-of-mass acceleration along g of
//   one_step:       one step from the truth's own history at every frame of the window (no noise)
//   noisy:          the same with the training's random-walk noise (model/training.h)
//   configuration:  the same current positions and velocity with a history that shows no
//                   acceleration (constant velocity): the part c the step takes from the
//                   configuration; k = one_step - configuration is the part it takes from the
//                   history's acceleration (the truth's history shows 1 g)
//   rollout:        the model's own rollout over the window from its first num_velocities + 1
//                   frames (least-squares fit, as free_fall_stats)
//   velocity_slope_down / _side:  the change of one_step per m/s of a uniform velocity added to the
//                   whole history (down along g / along x), by central differences at +-0.5 m/s
//                   (in g per m/s). The truth's fall does not depend on the velocity (Galilean
//                   invariance: nothing within reach moves relative to the block), so a step
//                   that has learned free flight has 0; anything else makes the fall depend on
//                   how fast the block happens to move.
//   by_neighbours:  the one step's fall per particle (not the centre of mass), summed over the
//                   window's frames and grouped by the particle's neighbours within R (its fluid
//                   neighbours at the current frame): the truth's is 1 g in every group, since a
//                   block in free flight is a lattice in translation. A step that falls slower
//                   the more neighbours a particle has has learned "surrounded by water" as
//                   "held up" (results/models/README.md, eighteenth session).
//   separation, relative_rms:  how the one step moves neighbours (pairs within R) relative to
//                   each other, in g, averaged over the window's frames: the mean of
//                   (a_i - a_j) . (x_i - x_j) / |x_i - x_j| (positive: they accelerate apart, the
//                   block expands) and the rms of |a_i - a_j|. The truth's are 0 (a lattice in
//                   translation); a step that puts resting water's pressure into a block in the
//                   air pushes its neighbours apart.
// A step that answers a history acceleration a_h with c + k a_h falls at c + k in one step and
// converges to c / (1 - k) in a rollout; with one velocity (num_velocities = 1) k = 0.
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "model/model.h"
#include "model/radius_graph.h"
#include "sdf/sdf.h"

namespace surfsup::model {

struct FreeFallResponse {
  int window = 0;             // frames 0..window of the free-fall window (0: no window)
  double truth = 0;           // the truth's acceleration over the window, in g
  double one_step = 0, noisy = 0, configuration = 0;
  double rollout = 0;         // NaN if the rollout stopped before the window's end
  double velocity_slope_down = 0, velocity_slope_side = 0;  // g per m/s
  // Entry n: the sum over particle-frames with n neighbours of the one step's fall (g), and their
  // count; the last entry holds kMaxNeighbours and more.
  static constexpr int kMaxNeighbours = 40;
  std::vector<double> fall_by_neighbours = std::vector<double>(kMaxNeighbours + 1, 0.0);
  std::vector<int> count_by_neighbours = std::vector<int>(kMaxNeighbours + 1, 0);
  double separation = 0, relative_rms = 0;  // g, see above
  double history() const { return one_step - configuration; }  // k
  // c / (1 - k); NaN when k = 1.
  double fixed_point() const;
};

// Over the pairs i < j with 0 < |x_i - x_j| < radius (x, a: N x 3; a in any unit): the mean of
// (a_i - a_j) . (x_i - x_j) / |x_i - x_j| and the rms of |a_i - a_j|, in a's unit; pairs = 0 (and
// both 0) when no two particles are that close. neighbours[i]: the other particles within radius
// of particle i (coincident ones included). Brute force, O(N^2).
struct NeighbourMotion {
  std::int64_t pairs = 0;
  double separation = 0, relative_rms = 0;
  std::vector<int> neighbours;
};
NeighbourMotion neighbour_motion(const Positions& x, const Positions& a, double radius);

// `frames`: the whole trajectory (frame 0 first, N x 3 each); the window starts at frame
// num_velocities. surface may be null (SURFSUP only: no solid); surface_particles for the GNS
// baseline (null otherwise). The noise uses `noise_std` (m per frame) and `seed`. Returns window 0
// (and nothing else) when the window holds fewer than min_window frames. Throws Error on a
// trajectory shorter than num_velocities + 3 frames.
FreeFallResponse free_fall_response(const Model<float>& model, const std::vector<Positions>& frames,
                                    const sdf::Sdf* surface, const Positions* surface_particles,
                                    const Eigen::Vector3d& container_lo, const Eigen::Vector3d& container_hi,
                                    const Eigen::Vector3d& gravity, double noise_std, std::uint64_t seed,
                                    int min_window = 10);

}  // namespace surfsup::model
