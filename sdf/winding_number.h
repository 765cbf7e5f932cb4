#pragma once
// Generalised winding numbers (Jacobson, Kavan and Sorkine-Hornung 2013): at a point p,
//   w(p) = (1 / 4 pi) sum over the triangles of the signed solid angle each subtends at p
// (Van Oosterom and Strackee 1983). w = 1 inside a closed mesh whose faces turn counter-clockwise
// seen from outside, 0 outside, and a smooth measure of "inside" for open, multi-part or
// self-intersecting meshes (scans with holes, furniture models): inside where w > 1/2.
#include <Eigen/Core>
#include <vector>

#include "io/mesh.h"
#include "sdf/sdf.h"

namespace surfsup::sdf {

// Exact, by brute force: O(points x faces), OpenMP over the points (results independent of the
// threads). w (resized to N) at each row of p (N x 3). Error if a face index is out of range. A
// point on the mesh gets the value of the solid angles as they come out (finite, not meaningful).
// The reference WindingNumberTree is tested against; use the tree for meshes of more than a few
// hundred faces.
void winding_numbers(const io::TriangleMesh& mesh, const Points& p, Eigen::VectorXd& w);

// Fast winding numbers (Barill, Dickson, Schmidt, Levin and Jacobson 2018, "Fast winding numbers
// for soups and clouds", SIGGRAPH): a bounding-sphere tree over the triangles (median split on
// the longest axis of the centroids, leaves of <= 8 triangles). A node whose sphere (centre: the
// area-weighted centroid c, radius r: the farthest vertex from c) lies farther than beta r from p
// is summed by the Taylor expansion of the solid-angle integrand n.(x - p)/|x - p|^3 about x = c
// to second order (the paper's p = 2), d = c - p:
//   4 pi w_node = N.d/|d|^3 + [tr T/|d|^3 - 3 d.T d/|d|^5]
//                 + 1/2 [-3 (2 sum_j (S_j d)_j + sum_j tr(S_j) d_j)/|d|^5 + 15 sum_j d_j d.S_j d/|d|^7],
//   N = sum_t A_t n_t,  T_kj = sum_t A_t (x_t - c)_k n_t,j  (x_t the centroid),
//   S_j = sum_t A_t n_t,j (1/A_t) int_t y y^T dA = sum_t A_t n_t,j (sum_i y_i y_i^T + s s^T) / 12
// (y = x - c, y_i the vertices, s = y_0 + y_1 + y_2: the moments are exact over flat triangles);
// nearer nodes are opened and their leaves summed exactly. The remainder is third order per node,
// so the error falls as beta^-3. Measured against the exact sum (tests/sdf/winding_number_test.cpp,
// bench/winding_number_bench.cpp): beta = 3 (the default) leaves |w - exact| below 2e-3 on
// furniture models of 15-46k faces, about 100x faster than brute force at 5000 points and 46k
// faces (results/bench/winding_number.md), and no point with |w - 1/2| > 1e-2 changes side.
// Thread-safe for concurrent queries after construction.
class WindingNumberTree {
 public:
  // Error if a face index is out of range or beta <= 1 (the expansion needs the point outside the
  // node's sphere). An empty mesh gives w = 0 everywhere.
  explicit WindingNumberTree(const io::TriangleMesh& mesh, double beta = 3.0);
  double operator()(const Eigen::Vector3d& p) const;
  // w (resized to N) at each row of p (N x 3); parallel (OpenMP) over the points.
  void evaluate(const Points& p, Eigen::VectorXd& w) const;

 private:
  struct Node {
    Eigen::Vector3d center, dipole;  // c and N
    Eigen::Matrix3d moment;          // T
    Eigen::Matrix3d second[3];       // S_j
    double radius = 0.0;
    int first = 0, count = 0;        // leaf: tris_[first, first + count); inner: count == 0
    int left = -1, right = -1;
  };
  struct Tri {
    Eigen::Vector3d a, b, c;
  };
  int build(std::vector<int>& order, const std::vector<Eigen::Vector3d>& centroids, int first, int count);

  double beta_;
  std::vector<Tri> tris_;    // in tree order
  std::vector<Node> nodes_;  // nodes_[0] is the root (none for an empty mesh)
};

}  // namespace surfsup::sdf
