#include "model/particle_track.h"

#include <cmath>
#include <limits>

#include "core/error.h"

namespace surfsup::model {

std::vector<TrackPoint> particle_track(std::span<const Positions> frames, Eigen::Index particle, int count, double dt,
                                       double radius) {
  if (frames.empty()) fail("particle_track: no frames");
  if (count < 1) fail("particle_track: count = {} must be at least 1", count);
  if (!(dt > 0) || !std::isfinite(dt)) fail("particle_track: dt = {} s must be positive", dt);
  if (!(radius > 0) || !std::isfinite(radius)) fail("particle_track: radius = {} m must be positive", radius);
  const int n_frames = static_cast<int>(frames.size());
  const int first = std::max(0, n_frames - count);
  for (int t = std::max(0, first - 2); t < n_frames; ++t) {
    if (particle < 0 || particle >= frames[static_cast<std::size_t>(t)].rows())
      fail("particle_track: particle {} out of range at frame {} ({} particles)", particle, t,
           frames[static_cast<std::size_t>(t)].rows());
  }
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double r2 = radius * radius;
  auto at = [&](int t) -> Eigen::Vector3d { return frames[static_cast<std::size_t>(t)].row(particle).transpose(); };
  std::vector<TrackPoint> track;
  track.reserve(static_cast<std::size_t>(n_frames - first));
  for (int t = first; t < n_frames; ++t) {
    TrackPoint p;
    p.frame = t;
    p.position = at(t);
    p.velocity = t >= 1 ? Eigen::Vector3d((at(t) - at(t - 1)) / dt) : Eigen::Vector3d::Constant(nan);
    p.acceleration =
        t >= 2 ? Eigen::Vector3d((at(t) - 2.0 * at(t - 1) + at(t - 2)) / (dt * dt)) : Eigen::Vector3d::Constant(nan);
    const Positions& x = frames[static_cast<std::size_t>(t)];
    for (Eigen::Index j = 0; j < x.rows(); ++j)
      if (j != particle && (x.row(j) - x.row(particle)).squaredNorm() <= r2) ++p.neighbours;
    track.push_back(p);
  }
  return track;
}

}  // namespace surfsup::model
