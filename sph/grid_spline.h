#pragma once
// A regular grid of nodes and the tricubic Catmull-Rom interpolation (C1) of values on it, with the
// exact gradient of the interpolant: the volume maps' node values (sph/volume_map.h,
// sph/sample_volume_map.h).
#include <Eigen/Core>
#include <vector>

#include "sdf/sdf.h"

namespace surfsup::sph {

struct GridSpline {
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();  // position of node (0, 0, 0) (m)
  double spacing = 1.0;                              // node spacing (m)
  Eigen::Vector3i dims = Eigen::Vector3i::Zero();    // nodes per axis (x fastest in the value arrays)

  // The grid of spacing `spacing` from box.lo covering `box` (at least 4 nodes per axis). Throws
  // Error beyond 2^28 nodes.
  static GridSpline covering(const sdf::Aabb& box, double spacing);

  Eigen::Index size() const { return static_cast<Eigen::Index>(dims.x()) * dims.y() * dims.z(); }
  // Node coordinates (i, j, k) of flat index idx, and the node's position.
  Eigen::Vector3i index(Eigen::Index idx) const {
    return Eigen::Vector3i(static_cast<int>(idx % dims.x()), static_cast<int>((idx / dims.x()) % dims.y()),
                           static_cast<int>(idx / (static_cast<Eigen::Index>(dims.x()) * dims.y())));
  }
  Eigen::Vector3d node(Eigen::Index idx) const {
    const Eigen::Vector3i c = index(idx);
    return origin + spacing * Eigen::Vector3d(c.x(), c.y(), c.z());
  }

  // Interpolates `values` (size() entries, x fastest) at x: the value and, where `grad` is not
  // null, the gradient (per m). Returns false where the 4^3 stencil leaves the grid (then nothing is
  // written). `any_nonzero` (may be null) is set to whether some stencil node is non-zero.
  bool eval(const std::vector<double>& values, const Eigen::Vector3d& x, double& value, Eigen::Vector3d* grad,
            bool* any_nonzero = nullptr) const;
};

}  // namespace surfsup::sph
