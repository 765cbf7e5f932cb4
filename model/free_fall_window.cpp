#include "model/free_fall_window.h"

#include <limits>

#include <Eigen/Dense>

#include "core/error.h"
#include "model/free_flight.h"
#include "model/metrics.h"

namespace surfsup::model {

int free_fall_window_end(const std::vector<Positions>& truth, const sdf::Sdf* surface, const Eigen::Vector3d& lo,
                         const Eigen::Vector3d& hi, double radius) {
  if (truth.empty()) fail("free_fall_window_end: no frames");
  Eigen::VectorXd F;
  Positions grad;  // not read: F is taken from values_and_gradients, the call this window has always used
  for (std::size_t t = 1; t < truth.size(); ++t) {
    const Positions& x = truth[t];
    if (x.rows() != truth[0].rows())
      fail("free_fall_window_end: frame {} has {} particles, frame 0 {}", t, x.rows(), truth[0].rows());
    if (surface) surface->values_and_gradients(x, F, grad);
    for (Eigen::Index i = 0; i < x.rows(); ++i)
      if (near_a_solid(surface ? F[i] : std::numeric_limits<double>::infinity(), x.row(i).transpose(), lo, hi, radius))
        return static_cast<int>(t) - 1;
  }
  return static_cast<int>(truth.size()) - 1;
}

double com_acceleration_along_g(const std::vector<Positions>& frames, int last, const Eigen::Vector3d& g_frame) {
  if (last < 2 || last >= static_cast<int>(frames.size()))
    fail("com_acceleration_along_g: window 0..{} of {} frames (need at least 3 frames in it)", last, frames.size());
  const double g = g_frame.norm();
  if (!(g > 0)) fail("com_acceleration_along_g: zero gravity");
  const Eigen::Vector3d u = g_frame / g;
  Eigen::MatrixXd A(last + 1, 3);
  Eigen::VectorXd b(last + 1);
  for (int t = 0; t <= last; ++t) {
    A.row(t) << 1.0, t, 0.5 * t * t;
    b[t] = frames[static_cast<std::size_t>(t)].colwise().mean().dot(u.transpose());
  }
  const Eigen::Vector3d c = A.colPivHouseholderQr().solve(b);
  return c[2] / g;
}

FreeFallStats free_fall_stats(const std::vector<Positions>& predicted, const std::vector<Positions>& truth, int last,
                              const Eigen::Vector3d& g_frame) {
  FreeFallStats s;
  s.last = last;
  s.predicted_accel = com_acceleration_along_g(predicted, last, g_frame);
  s.truth_accel = com_acceleration_along_g(truth, last, g_frame);
  double sum = 0;
  for (int t = 1; t <= last; ++t) sum += chamfer_distance(predicted[static_cast<std::size_t>(t)], truth[static_cast<std::size_t>(t)]);
  s.mean_chamfer = sum / last;
  return s;
}

}  // namespace surfsup::model
