#pragma once
// Samples of a triangle mesh's signed distance for fitting neural SDFs (sdf/siren_fit.h, the
// DeepSDF shape families of sdf/sdf_family.h): points near the surface and in a box, each with its
// signed distance (negative inside).
//
// Sign: from the generalised winding number (sdf/winding_number.h), inside where |w| > 1/2, for
// every mesh. For a closed, consistently oriented mesh with no intersecting parts this is the
// sign of its pseudo-normals (sdf/mesh_distance.h); but a watertight mesh may be several closed
// parts that intersect, or have parts turned inside out (furniture models do: 15 of the 63 chairs
// are watertight, and on two of them the pseudo-normals, whose sign is that of the nearest face,
// put 10-12 % of the samples on the wrong side, inside one part where another part's face is
// nearer). w counts every part, and |w| takes an inside-out part (w = -1) as solid. The winding
// number comes from the fast tree (WindingNumberTree), O(log faces) per point away from the mesh.
#include <cstdint>

#include <Eigen/Core>

#include "io/mesh.h"
#include "sdf/sdf.h"

namespace surfsup::sdf {

class MeshDistance;

// Signed distances of the rows of p (N x 3) to md's mesh, as above.
//
// min_thickness t > 0 (m) makes every part at least about t thick: a face is thin where the
// solid does not reach t behind it (the point its centroid - t n is not inside, by the winding
// number; faces of zero area are skipped), and the solid is united with the shell of half-width
// t / 2 around the thin faces: sdf = min(sdf, d_thin - t / 2), d_thin the unsigned distance to
// them. An open sheet (zero thickness) becomes a plate t thick, a board 2 mm thick one of
// 2 mm + t; faces with the solid t behind them, and so every part thicker than t, are unchanged.
// Why (problems/sdf/chairs.toml): a DeepSDF family, one network shared by many shapes, lost parts
// a few mm thick (86 % of the beach chair's inside samples decoded as outside), and water of
// 2.5 cm particles does not resolve them either. t = 0: the mesh as it is.
Eigen::VectorXd signed_distances(const MeshDistance& md, const Points& p, double min_thickness = 0.0);

// The faces of `mesh` that are thin for min_thickness t > 0, as above (the same vertices, a subset
// of the faces; possibly none).
io::TriangleMesh thin_faces(const io::TriangleMesh& mesh, double min_thickness);

// n points uniform in the box [lo, hi], deterministic for the seed.
Points uniform_box(int n, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, std::uint64_t seed);

// p with Gaussian noise per axis: standard deviation sigma_a on even rows, sigma_b on odd rows.
Points jitter(const Points& p, double sigma_a, double sigma_b, std::uint64_t seed);

// The seeds of one sampling run's independent streams.
inline std::uint64_t mix_seed(std::uint64_t seed, std::uint64_t k) {
  return seed * 0x9E3779B97F4A7C15ull + k * 0xBF58476D1CE4E5B9ull + 1;
}

}  // namespace surfsup::sdf
