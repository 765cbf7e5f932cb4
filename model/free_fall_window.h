#pragma once
// The free-fall window of a ground-truth trajectory and a rollout's accuracy over it (issue
// "Learned simulator v2"): while no particle of the truth is within `radius` of the surface or a
// container wall, nothing outside the water acts on it, so its centre of mass falls at exactly g,
// whatever the blocks do inside (several blocks may meet in the air). A learned model must
// reproduce that; in the window the truth is often a rigid translation of a lattice.
//
// Frames are numbered as in a rollout: 0 is the last given (history) frame, 1.. the predicted.
// The window is [0, last]: last is the frame before the first truth frame t >= 1 with some
// particle at F <= radius or within radius of a wall (the trajectory's last frame if none).
//
// Over the window: the centre of mass's position along g is fitted by least squares with
// c0 + c1 t + a t^2 / 2 (t in frames), and a is reported in units of |g| dt^2 (1 = free fall),
// for the prediction and the truth; the mean Chamfer distance (model/metrics.h) over frames
// 1..last.
#include <vector>

#include <Eigen/Core>

#include "model/radius_graph.h"
#include "sdf/sdf.h"

namespace surfsup::model {

// The last frame of the window (0 if the truth touches something at frame 1, or has 1 frame).
// surface may be null. Throws Error if `truth` is empty or the particle counts differ.
int free_fall_window_end(const std::vector<Positions>& truth, const sdf::Sdf* surface, const Eigen::Vector3d& lo,
                         const Eigen::Vector3d& hi, double radius);

// Acceleration of the centre of mass along `g_frame` (m per frame^2, nonzero) over frames 0..last
// in units of |g_frame| (least squares, above). Throws Error if last < 2 or last >= frames.size().
double com_acceleration_along_g(const std::vector<Positions>& frames, int last, const Eigen::Vector3d& g_frame);

struct FreeFallStats {
  int last = 0;                 // the window's last frame (frames 0..last)
  double predicted_accel = 0;   // in g (1 = free fall)
  double truth_accel = 0;       // in g
  double mean_chamfer = 0;      // m, over frames 1..last
};

// The statistics over the window [0, last] of a prediction against its truth (frames aligned,
// both with at least last + 1 frames). Throws Error if last < 2 or the frames are too few.
FreeFallStats free_fall_stats(const std::vector<Positions>& predicted, const std::vector<Positions>& truth, int last,
                              const Eigen::Vector3d& g_frame);

}  // namespace surfsup::model
