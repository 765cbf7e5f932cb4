#pragma once
// Marching cubes: the iso-surface of a ScalarGrid as a closed, consistently oriented triangle mesh
// (DESIGN.md, sdf/).
//
// Method. The 256-case table is built at first use, not typed in: for each sign configuration
// of a cell's 8 corners, each of the 6 cell faces is walked counter-clockwise (seen from outside
// the cell); every maximal run of inside corners on that walk gives one segment from the edge
// where the run begins to the edge where it ends. Ambiguous faces (two diagonal inside corners)
// therefore always separate the inside corners, a rule that depends only on the face's own
// corners, so the two cells sharing a face cut it identically. The segments of a cell chain into
// closed directed loops, which are triangulated (minimum total diagonal length) without any
// diagonal between two vertices on a common cell face, so every triangle edge is either a face
// segment (shared with exactly one triangle of the neighbouring cell) or a diagonal internal to
// one loop. Hence, for a surface that does not reach the grid boundary, the mesh is an oriented
// 2-manifold: every edge is shared by exactly two faces, once in each direction, and every
// vertex's one-ring is a single disk.
//
// Conventions. Inside = value < iso; a value exactly == iso counts as outside. Vertices lie on
// grid edges whose ends are on opposite sides (one vertex per grid edge, shared by the up to 4
// cells around it), placed by linear interpolation with the parameter clamped to
// [1e-6, 1 - 1e-6] so vertices never coincide with nodes or with each other. Faces are
// counter-clockwise seen from outside (normal points towards values > iso). No triangle is
// dropped: where nodes lie exactly on the iso-surface, triangles can be slivers (edges of 1e-6
// cells), which keeps the mesh manifold; MeshDistance handles them.
#include <Eigen/Core>

#include "io/mesh.h"
#include "sdf/scalar_grid.h"
#include "sdf/sdf.h"

namespace surfsup::sdf {

// Iso-surface {value == iso} of g (metres, the grid's frame). Throws Error if g is malformed
// (ScalarGrid::check) or holds a non-finite value (naming the node). A surface that reaches the
// grid boundary is left open there.
io::TriangleMesh marching_cubes(const ScalarGrid& g, double iso = 0.0);

// Mesh of the zero set of f inside [lo, hi]: f is sampled with `resolution` cubic cells along
// the longest side of [lo, hi], on a grid grown by one cell on every side whose boundary nodes
// are forced to count as outside (max(F, 0)). The result is therefore always closed; parts of the
// solid beyond one cell outside [lo, hi] are cut off and capped. Throws Error as sample_grid.
io::TriangleMesh mesh_sdf(const Sdf& f, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, int resolution);

namespace detail {
// The generated case table, exposed for tests: for configuration c (bit i set = corner i inside;
// corner i at (i & 1, (i >> 1) & 1, (i >> 2) & 1)), the triangles as triples of cell edge ids.
// Edge e = 4 * axis + m joins corner `edge_corner(e, 0)` to `edge_corner(e, 1)` along `axis`.
struct McCase {
  int num_triangles = 0;
  int tri[16][3] = {};
};
const McCase& mc_case(int config);
int edge_corner(int edge, int end);
}  // namespace detail

}  // namespace surfsup::sdf
