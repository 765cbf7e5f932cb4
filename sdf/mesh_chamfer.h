#pragma once
// The Chamfer distance between two triangle meshes' surfaces, as DeepSDF reports reconstructions:
// n points uniform by area on each (sdf/surface_sampling.h), each point's exact distance to the
// other mesh (sdf/mesh_distance.h), and the mean of the two directions' mean distances (metres).
#include <cstdint>

#include "io/mesh.h"

namespace surfsup::sdf {

struct MeshChamfer {
  double a_to_b = 0, b_to_a = 0;  // mean distance of a's points to b, of b's to a (m)
  double chamfer() const { return 0.5 * (a_to_b + b_to_a); }
};

// Throws Error if either mesh has no face of positive area.
MeshChamfer mesh_chamfer(const io::TriangleMesh& a, const io::TriangleMesh& b, int n, std::uint64_t seed);

}  // namespace surfsup::sdf
