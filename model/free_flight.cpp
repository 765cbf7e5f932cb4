#include "model/free_flight.h"

#include <cmath>
#include <limits>

#include "core/error.h"

namespace surfsup::model {

FreeFlightStats pool(const FreeFlightStats& a, const FreeFlightStats& b) {
  FreeFlightStats s;
  s.samples = a.samples + b.samples;
  if (s.samples == 0) return s;
  const double na = static_cast<double>(a.samples), nb = static_cast<double>(b.samples);
  const double n = na + nb;
  s.along_g = (a.along_g * na + b.along_g * nb) / n;
  s.rms_error = std::sqrt((a.rms_error * a.rms_error * na + b.rms_error * b.rms_error * nb) / n);
  return s;
}

FreeFlightAccumulator::FreeFlightAccumulator(const sdf::Sdf* surface, const Eigen::Vector3d& lo,
                                             const Eigen::Vector3d& hi, double radius, const Eigen::Vector3d& g_frame)
    : surface_(surface), lo_(lo), hi_(hi), g_(g_frame), radius_(radius) {
  if (!(radius > 0) || !std::isfinite(radius)) fail("free flight: radius = {} must be positive", radius);
  if (!lo.allFinite() || !hi.allFinite() || !(lo.array() < hi.array()).all())
    fail("free flight: container [{}, {}, {}] - [{}, {}, {}] is empty", lo[0], lo[1], lo[2], hi[0], hi[1], hi[2]);
  if (!g_frame.allFinite() || !(g_frame.squaredNorm() > 0)) fail("free flight: gravity must be finite and non-zero");
}

void FreeFlightAccumulator::add_frame(const Positions& p) {
  if (frames_ > 0 && p.rows() != curr_.rows())
    fail("free flight: frame {} has {} particles, the ones before {}", frames_, p.rows(), curr_.rows());
  if (frames_ >= 2) {
    // Frame t = curr_: free particles have one incoming edge (their self-edge).
    builder_.build(curr_, radius_, graph_);
    if (surface_) surface_->values(curr_, F_);
    in_degrees(graph_, degree_);
    const double g2 = g_.squaredNorm();
    constexpr double kNoSurface = std::numeric_limits<double>::infinity();
    for (Eigen::Index i = 0; i < curr_.rows(); ++i) {
      const Eigen::Vector3d x = curr_.row(i).transpose();
      if (!touches_nothing(degree_[static_cast<std::size_t>(i)], surface_ ? F_[i] : kNoSurface, x, lo_, hi_, radius_))
        continue;
      const Eigen::Vector3d a = p.row(i).transpose() - 2.0 * x + prev_.row(i).transpose();
      along_sum_ += a.dot(g_) / g2;
      error_sum_ += (a - g_).squaredNorm() / g2;
      ++samples_;
    }
  }
  prev_.swap(curr_);
  curr_ = p;
  ++frames_;
}

FreeFlightStats FreeFlightAccumulator::result() const {
  FreeFlightStats s;
  s.samples = samples_;
  if (samples_ > 0) {
    s.along_g = along_sum_ / static_cast<double>(samples_);
    s.rms_error = std::sqrt(error_sum_ / static_cast<double>(samples_));
  }
  return s;
}

}  // namespace surfsup::model
