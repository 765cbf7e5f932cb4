#pragma once
// The recent history of one particle of a trajectory, to see how a rollout failed: `surfsup
// rollout` prints it for the particle that left the container (model/rollout.h, RolloutStatus).
#include <span>
#include <vector>

#include <Eigen/Core>

#include "model/radius_graph.h"

namespace surfsup::model {

struct TrackPoint {
  int frame = 0;
  Eigen::Vector3d position;      // m
  Eigen::Vector3d velocity;      // m/s, (p_t - p_{t-1}) / dt; NaN at frame 0
  Eigen::Vector3d acceleration;  // m/s^2, (p_t - 2 p_{t-1} + p_{t-2}) / dt^2; NaN at frames 0 and 1
  int neighbours = 0;            // other particles within `radius` at frame t
};

// Frames max(0, F - count) .. F - 1 of particle `particle` (F = frames.size()), oldest first.
// Throws Error if frames is empty, the particle is out of range in any of those frames, count < 1,
// or dt or radius is not positive.
std::vector<TrackPoint> particle_track(std::span<const Positions> frames, Eigen::Index particle, int count, double dt,
                                       double radius);

}  // namespace surfsup::model
