#pragma once
// Generalised winding numbers (Jacobson, Kavan and Sorkine-Hornung 2013): at a point p,
//   w(p) = (1 / 4 pi) sum over the triangles of the signed solid angle each subtends at p
// (Van Oosterom and Strackee 1983). w = 1 inside a closed mesh whose faces turn counter-clockwise
// seen from outside, 0 outside, and a smooth measure of "inside" for open, multi-part or
// self-intersecting meshes (scans with holes, furniture models): inside where w > 1/2.
// Brute force, O(points x faces), OpenMP over the points (results independent of the threads).
#include <Eigen/Core>

#include "io/mesh.h"
#include "sdf/sdf.h"

namespace surfsup::sdf {

// w (resized to N) at each row of p (N x 3). Error if a face index is out of range. A point on
// the mesh gets the value of the solid angles as they come out (finite, not meaningful).
void winding_numbers(const io::TriangleMesh& mesh, const Points& p, Eigen::VectorXd& w);

}  // namespace surfsup::sdf
