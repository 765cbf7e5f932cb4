#pragma once
// The fine lattice that the volume maps' node balls share (sph/volume_map.h,
// sph/sample_volume_map.h): points origin + delta (a - half, b - half, c - half) for (a, b, c) over
// `dims`, a fastest. tabulate_on_lattice evaluates the surface's F at every point once — through
// Sdf::values, slab by slab, where the surface prefers batches (a neural SDF), else point by point
// in parallel — and stores transform(F) per point (index a + b dims.x + c dims.x dims.y).
#include <Eigen/Core>
#include <cstddef>
#include <vector>

#include "sdf/sdf.h"

namespace surfsup::sph {

inline Eigen::Vector3d fine_lattice_point(const Eigen::Vector3d& origin, double delta, int half, Eigen::Index a, Eigen::Index b,
                                          Eigen::Index c) {
  return Eigen::Vector3d(origin + delta * Eigen::Vector3d(static_cast<double>(a - half), static_cast<double>(b - half),
                                                          static_cast<double>(c - half)));
}

template <class T, class Transform>
std::vector<T> tabulate_on_lattice(const sdf::Sdf& f, const Eigen::Vector3d& origin, double delta, int half,
                                   const Eigen::Vector3i& dims, Transform transform) {
  const Eigen::Index fy = dims.x(), fz = static_cast<Eigen::Index>(dims.x()) * dims.y();
  std::vector<T> out(static_cast<std::size_t>(fz * dims.z()));
  if (f.prefers_batches()) {
    sdf::Points slab(fz, 3);
    Eigen::VectorXd F;
    for (Eigen::Index c = 0; c < dims.z(); ++c) {
      for (Eigen::Index b = 0; b < dims.y(); ++b)
        for (Eigen::Index a = 0; a < dims.x(); ++a) slab.row(a + b * fy) = fine_lattice_point(origin, delta, half, a, b, c).transpose();
      f.values(slab, F);  // parallel inside
      for (Eigen::Index q = 0; q < fz; ++q) out[static_cast<std::size_t>(q + c * fz)] = transform(F[q]);
    }
  } else {
#pragma omp parallel for schedule(static)
    for (Eigen::Index c = 0; c < dims.z(); ++c)
      for (Eigen::Index b = 0; b < dims.y(); ++b)
        for (Eigen::Index a = 0; a < dims.x(); ++a) {
          const Eigen::Vector3d y = fine_lattice_point(origin, delta, half, a, b, c);
          out[static_cast<std::size_t>(a + b * fy + c * fz)] = transform(f.eval(sdf::Vec3<double>(y.x(), y.y(), y.z()), -1));
        }
  }
  return out;
}

}  // namespace surfsup::sph
