#pragma once
// Uniform random points on a triangle mesh (DESIGN.md, sdf/: the GNS baseline's surface particles).
//
// Each point picks a triangle with probability area / total area (binary search in the
// cumulative areas) and a uniform point in it (r1, r2 uniform: s = sqrt(r1),
// p = (1 - s) a + s (1 - r2) b + s r2 c). Random numbers come from std::mt19937_64 converted to
// [0, 1) by taking the top 53 bits, so a seed gives the same points on every platform and
// standard library. Zero-area triangles are never picked.
#include <Eigen/Core>
#include <cstdint>

#include "io/mesh.h"
#include "sdf/sdf.h"

namespace surfsup::sdf {

struct SurfaceSamples {
  Points points;         // n x 3, metres
  Points normals;        // n x 3, unit outward normal of the triangle each point lies on
  Eigen::VectorXi faces; // n, index of that triangle in the mesh
};

// n points (n x 3) uniform by area on m. Deterministic for a seed. Throws Error if n < 0, a face
// index is out of range, or the mesh has no face of positive area (for n > 0).
Points sample_surface(const io::TriangleMesh& m, int n, std::uint64_t seed);
// The same points (identical for the same seed) with their triangles and normals.
SurfaceSamples sample_surface_with_normals(const io::TriangleMesh& m, int n, std::uint64_t seed);

}  // namespace surfsup::sdf
