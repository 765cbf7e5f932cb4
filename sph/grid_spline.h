#pragma once
// Tricubic Catmull-Rom interpolation (C1) of values on a regular grid, with the exact gradient of
// the interpolant: the volume maps' node values (sph/volume_map.h, sph/sample_volume_map.h).
#include <Eigen/Core>
#include <vector>

namespace surfsup::sph {

struct GridSpline {
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();  // position of node (0, 0, 0) (m)
  double spacing = 1.0;                              // node spacing (m)
  Eigen::Vector3i dims = Eigen::Vector3i::Zero();    // nodes per axis (x fastest in the value arrays)

  // Interpolates `values` (dims.prod() entries, x fastest) at x: value and gradient (per m).
  // Returns false where the 4^3 stencil leaves the grid (then nothing is written). `any_nonzero`
  // (may be null) is set to whether some stencil node is non-zero.
  bool eval(const std::vector<double>& values, const Eigen::Vector3d& x, double& value, Eigen::Vector3d& grad,
            bool* any_nonzero = nullptr) const;
};

}  // namespace surfsup::sph
