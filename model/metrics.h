#pragma once
// Rollout metrics of SURFSUP (DESIGN.md, model/; Mani et al. 2023, Table 1), comparing a
// predicted trajectory with the ground truth frame by frame (same frames, any particle counts).
//
//   chamfer(P, Q)          = mean_{p in P} min_{q in Q} |p - q| + mean_{q in Q} min_{p in P} |q - p|
//                            (metres; 0 iff the clouds coincide as sets)
//   mean Chamfer           = chamfer of each frame, averaged over the frames compared
//   Chamfer surface        = the same distance restricted to the particles near the surface
//                            (F < alpha) of each cloud, both directions, summed over the frames
//                            (a frame where either restricted cloud is empty adds 0, and the
//                            number of such frames is reported, with the frames where only the
//                            predicted or only the true cloud is empty: there the prediction is
//                            wrong near the surface and the sum does not see it)
//   inside                 = number of predicted particles with F < 0, summed over the frames
//   mean F inside          = mean of F over those (predicted particle, frame) pairs (m, <= 0;
//                            0 when none is inside)
// Nearest neighbours are exact (brute force over contiguous coordinates; the clouds have a few
// thousand particles at most).
#include <vector>

#include <Eigen/Core>

#include "model/radius_graph.h"
#include "sdf/sdf.h"

namespace surfsup::model {

// One-directional mean nearest-neighbour distance from a to b (a, b non-empty; Error otherwise).
double mean_nearest_distance(const Positions& a, const Positions& b);
// Symmetric Chamfer distance of two non-empty clouds.
double chamfer_distance(const Positions& a, const Positions& b);

struct RolloutMetrics {
  int frames = 0;                  // frames compared
  double mean_chamfer = 0.0;       // m
  double chamfer_surface = 0.0;    // m, summed over frames
  int chamfer_surface_empty = 0;   // frames where a restricted cloud was empty
  int surface_missed = 0;          // ... where only the predicted one was (the truth touches)
  int surface_extra = 0;           // ... where only the true one was (the prediction touches)
  std::int64_t inside = 0;         // particle-frames
  double mean_f_inside = 0.0;      // m
  // One entry per frame compared, in order: that frame's Chamfer distance (m), and its Chamfer
  // surface (m; NaN where a restricted cloud was empty). Their sums over frames give mean_chamfer
  // (divided by frames) and chamfer_surface (NaN entries left out).
  std::vector<double> chamfer_by_frame, chamfer_surface_by_frame;
};

// Accumulates the metrics one frame at a time.
class MetricsAccumulator {
 public:
  // surface may be null (no surface: surface terms stay 0); alpha > 0 (m).
  MetricsAccumulator(const sdf::Sdf* surface, double alpha);
  // Adds one frame: predicted and ground-truth positions (each non-empty).
  void add_frame(const Positions& predicted, const Positions& truth);
  RolloutMetrics result() const;

 private:
  const sdf::Sdf* surface_;
  double alpha_;
  RolloutMetrics m_;
  double chamfer_sum_ = 0.0, f_inside_sum_ = 0.0;
  Eigen::VectorXd f_pred_, f_true_;
};

}  // namespace surfsup::model
