#include "sph/grid_spline.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"

namespace surfsup::sph {
namespace {
// Catmull-Rom weights (and their derivatives in t) of nodes c-1, c, c+1, c+2 at c + t.
void catmull_rom(double t, double w[4], double dw[4]) {
  const double t2 = t * t, t3 = t2 * t;
  w[0] = 0.5 * (-t3 + 2 * t2 - t);
  w[1] = 0.5 * (3 * t3 - 5 * t2 + 2);
  w[2] = 0.5 * (-3 * t3 + 4 * t2 + t);
  w[3] = 0.5 * (t3 - t2);
  dw[0] = 0.5 * (-3 * t2 + 4 * t - 1);
  dw[1] = 0.5 * (9 * t2 - 10 * t);
  dw[2] = 0.5 * (-9 * t2 + 8 * t + 1);
  dw[3] = 0.5 * (3 * t2 - 2 * t);
}
}  // namespace

GridSpline GridSpline::covering(const sdf::Aabb& box, double spacing) {
  GridSpline g{box.lo, spacing, Eigen::Vector3i::Zero()};
  for (int k = 0; k < 3; ++k) g.dims(k) = std::max(4, static_cast<int>(std::ceil((box.hi(k) - box.lo(k)) / spacing)) + 1);
  if (g.size() > (Eigen::Index(1) << 28)) fail("volume map: {} nodes is too many (spacing {} m)", g.size(), spacing);
  return g;
}

bool GridSpline::eval(const std::vector<double>& values, const Eigen::Vector3d& x, double& value, Eigen::Vector3d* grad,
                      bool* any_nonzero) const {
  const Eigen::Vector3d u = (x - origin) / spacing;
  int c[3];
  double w[3][4], dw[3][4];
  for (int k = 0; k < 3; ++k) {
    // The stencil c-1 .. c+2 must lie inside the grid.
    if (!(u(k) >= 1.0 && u(k) < dims(k) - 2)) return false;
    c[k] = static_cast<int>(u(k));
    catmull_rom(u(k) - c[k], w[k], dw[k]);
  }
  const Eigen::Index sy = dims.x(), sz = static_cast<Eigen::Index>(dims.x()) * dims.y();
  double val = 0.0, gx = 0.0, gy = 0.0, gz = 0.0;
  bool any = false;
  for (int c2 = 0; c2 < 4; ++c2) {
    for (int c1 = 0; c1 < 4; ++c1) {
      const double* row = values.data() + (c[0] - 1) + (c[1] - 1 + c1) * sy + (c[2] - 1 + c2) * sz;
      double rv = 0.0, rd = 0.0;
      for (int c0 = 0; c0 < 4; ++c0) {
        rv += w[0][c0] * row[c0];
        rd += dw[0][c0] * row[c0];
        any = any || row[c0] != 0.0;
      }
      val += w[1][c1] * w[2][c2] * rv;
      if (!grad) continue;
      gx += w[1][c1] * w[2][c2] * rd;
      gy += dw[1][c1] * w[2][c2] * rv;
      gz += w[1][c1] * dw[2][c2] * rv;
    }
  }
  value = val;
  if (grad) *grad = Eigen::Vector3d(gx, gy, gz) / spacing;
  if (any_nonzero) *any_nonzero = any;
  return true;
}

}  // namespace surfsup::sph
