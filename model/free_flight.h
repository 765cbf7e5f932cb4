#pragma once
// Free-flight check of a trajectory: a particle that touches nothing falls at exactly g. The SPH
// ground truth does (along_g 1.000, rms_error 0.03-0.06 g, from neighbours just beyond R;
// `surfsup evaluate` prints it beside each model's); a learned model need not, and spray that
// falls too slowly climbs to the container lid.
//
// A particle is free at frame t when no other particle lies within `radius` of it, F(p) > radius
// (when there is a surface), and it is farther than `radius` from every container wall. Its
// acceleration is the second difference a_t = p_{t+1} - 2 p_t + p_{t-1} (m per frame^2), compared
// with g_frame = g dt^2:
//   along_g   = mean over samples of (a . g_frame) / |g_frame|^2      (1 for exact free fall)
//   rms_error = sqrt(mean over samples of |a - g_frame|^2) / |g_frame|  (0 for exact free fall)
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "model/radius_graph.h"
#include "sdf/sdf.h"

namespace surfsup::model {

struct FreeFlightStats {
  std::int64_t samples = 0;  // (particle, frame) pairs that were free
  double along_g = 0.0;      // 0 when samples == 0
  double rms_error = 0.0;    // 0 when samples == 0
};

// Whether x is within margin of a solid: F <= margin (a NaN F counts as near; pass +infinity
// without a surface) or x within margin of a wall of [lo, hi] (m). touches_nothing, the
// free-fall window (model/free_fall_window.h) and the near-solid one-step terms of the multi-step
// loss (model/training.h) share it.
inline bool near_a_solid(double F, const Eigen::Vector3d& x, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi,
                         double margin) {
  return !(F > margin) || (x - lo).minCoeff() <= margin || (hi - x).minCoeff() <= margin;
}

// Whether a particle touches nothing, as defined above with `margin` for the radius: in_degree,
// its incoming edges in the radius graph with its self-edge, is at most 1; F > margin (pass
// +infinity without a surface); x is farther than margin from every wall of [lo, hi] (m). The
// free-flight statistics sample these particles, and training weights them by free_lambda.
inline bool touches_nothing(std::int32_t in_degree, double F, const Eigen::Vector3d& x, const Eigen::Vector3d& lo,
                            const Eigen::Vector3d& hi, double margin) {
  return in_degree <= 1 && !near_a_solid(F, x, lo, hi, margin);
}

// The statistics of the union of both sample sets (weighted by their counts).
FreeFlightStats pool(const FreeFlightStats& a, const FreeFlightStats& b);

// Accumulates over consecutive frames of one trajectory (same particle count in every frame).
class FreeFlightAccumulator {
 public:
  // surface may be null (no surface); lo < hi (m); radius > 0 (m); g_frame != 0 (m per frame^2).
  // Throws Error otherwise.
  FreeFlightAccumulator(const sdf::Sdf* surface, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, double radius,
                        const Eigen::Vector3d& g_frame);
  // The next frame; samples the frame before it once three frames are known. Throws Error when
  // the particle count changes.
  void add_frame(const Positions& p);
  FreeFlightStats result() const;

 private:
  const sdf::Sdf* surface_;
  Eigen::Vector3d lo_, hi_, g_;
  double radius_;
  int frames_ = 0;
  Positions prev_, curr_;  // frames t - 1 and t
  RadiusGraphBuilder builder_;
  Graph graph_;
  Eigen::VectorXd F_;
  std::vector<std::int32_t> degree_;  // incoming edges per particle of frame t
  std::int64_t samples_ = 0;
  double along_sum_ = 0.0, error_sum_ = 0.0;
};

}  // namespace surfsup::model
