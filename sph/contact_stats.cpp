#include "sph/contact_stats.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"

namespace surfsup::sph {

std::vector<ContactFrame> contact_series(const Trajectory& t, double above_height) {
  const int frames = t.num_frames(), n = t.num_particles();
  if (frames < 1 || n < 1) fail("contact statistics: the trajectory has no frames or no particles");
  const sdf::SdfPtr surface = t.surface();
  const double dt = t.settings.frame_dt;
  const Eigen::Vector3d lo = t.container_min, hi = t.container_max;
  auto pos = [&t](int f, int i) { return t.position(f, i); };
  std::vector<ContactFrame> out(static_cast<std::size_t>(frames));
#pragma omp parallel for schedule(dynamic, 4)
  for (int f = 0; f < frames; ++f) {
    ContactFrame& c = out[static_cast<std::size_t>(f)];
    c.time = t.times.size() == static_cast<std::size_t>(frames) ? t.times[static_cast<std::size_t>(f)] : f * dt;
    std::vector<double> heights(static_cast<std::size_t>(n));
    c.wall_min = c.surface_min = std::numeric_limits<double>::infinity();
    c.max_x = -std::numeric_limits<double>::infinity();
    double sum_z = 0.0, ke = 0.0;
    int above = 0;
    const int fa = std::max(f - 1, 0), fb = std::min(f + 1, frames - 1);
    for (int i = 0; i < n; ++i) {
      const Eigen::Vector3d x = pos(f, i);
      heights[static_cast<std::size_t>(i)] = x.z() - lo.z();
      c.wall_min = std::min({c.wall_min, x.x() - lo.x(), hi.x() - x.x(), x.y() - lo.y(), hi.y() - x.y()});
      c.max_x = std::max(c.max_x, x.x());
      if (surface) c.surface_min = std::min(c.surface_min, surface->eval(sdf::Vec3<double>(x.x(), x.y(), x.z()), -1));
      sum_z += x.z();
      above += x.z() > above_height;
      if (fb > fa) ke += 0.5 * ((pos(fb, i) - pos(fa, i)) / ((fb - fa) * dt)).squaredNorm();
    }
    std::sort(heights.begin(), heights.end());
    c.floor_min = heights.front();
    c.floor_p01 = heights[static_cast<std::size_t>(std::floor(0.01 * (n - 1)))];
    c.com_z = sum_z / n;
    c.above = static_cast<double>(above) / n;
    c.kinetic = ke / n;
  }
  return out;
}

double min_after(const std::vector<ContactFrame>& s, double t0, double ContactFrame::*field) {
  double m = std::numeric_limits<double>::infinity();
  for (const auto& c : s)
    if (c.time >= t0 - 1e-9) m = std::min(m, c.*field);
  return m;
}

double max_after(const std::vector<ContactFrame>& s, double t0, double ContactFrame::*field) {
  double m = -std::numeric_limits<double>::infinity();
  for (const auto& c : s)
    if (c.time >= t0 - 1e-9) m = std::max(m, c.*field);
  return m;
}

const ContactFrame& at_time(const std::vector<ContactFrame>& s, double t) {
  if (s.empty()) fail("contact statistics: empty series");
  return *std::min_element(s.begin(), s.end(),
                           [t](const ContactFrame& a, const ContactFrame& b) { return std::abs(a.time - t) < std::abs(b.time - t); });
}

}  // namespace surfsup::sph
