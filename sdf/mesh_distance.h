#pragma once
// MeshDistance: exact closest points and signed distances to a closed triangle mesh
// (DESIGN.md, sdf/: grid SDFs built from meshes).
//
// Closest point: an AABB tree (built once, median split on the longest axis of the triangle
// centroids, leaves of <= 4 triangles) searched by branch and bound (nearer child first, boxes
// farther than the best distance so far pruned), with the exact point-triangle closest point
// classified into face / edge / vertex region (Ericson, Real-Time Collision Detection, 5.1.5).
// Sign: angle-weighted pseudo-normals (Baerentzen & Aanaes 2005) — the face normal in the face
// region, n1 + n2 of the two faces at an edge, the angle-weighted sum of the incident face normals
// at a vertex; the point is outside where (p - closest) . pseudo-normal > 0. This is exact for a
// closed, consistently oriented (edge-)manifold mesh. Degenerate (zero-area) triangles contribute
// no normal and are searched as their three edges.
//
// Thread-safe for concurrent queries after construction.
#include <Eigen/Core>
#include <vector>

#include "io/mesh.h"
#include "sdf/sdf.h"

namespace surfsup::sdf {

class MeshDistance {
 public:
  // Takes the mesh (metres; faces CCW seen from outside). Throws Error if it has no faces, a
  // vertex is not finite, a face index is out of range or repeats a vertex, or (require_closed)
  // the mesh is not closed and consistently oriented: the message counts the edges not shared by
  // exactly two faces and the edges whose two faces traverse them in the same direction. With
  // require_closed = false such a mesh is taken, closed() is false and signed_distance is the
  // unsigned distance (the sign then comes from elsewhere, e.g. sdf/winding_number.h).
  explicit MeshDistance(io::TriangleMesh mesh, bool require_closed = true);
  bool closed() const { return closed_; }

  struct Closest {
    Eigen::Vector3d point = Eigen::Vector3d::Zero();  // nearest point on the mesh
    int face = -1;                                    // its triangle (mesh face index)
    double distance = 0.0;                            // |p - point| >= 0
    double signed_distance = 0.0;                     // negative inside the mesh (closed meshes; else = distance)
  };
  // For a non-finite p: face -1 and NaN distances (a numerical outcome, not an Error).
  Closest closest(const Eigen::Vector3d& p) const;
  double signed_distance(const Eigen::Vector3d& p) const { return closest(p).signed_distance; }
  // out (resized to N) = signed distance of each row of p (N x 3). Parallel (OpenMP) over points.
  void signed_distances(const Points& p, Eigen::VectorXd& out) const;

  const io::TriangleMesh& mesh() const { return mesh_; }

 private:
  struct Tri {
    Eigen::Vector3d a, b, c;
    int face;         // original face index
    bool degenerate;  // (near) zero area: searched as its three edges
  };
  struct Node {
    Eigen::Vector3d lo, hi;
    int first = 0, count = 0;  // leaf: tris_[first, first + count); inner: count == 0
    int left = -1, right = -1;
  };
  int build(std::vector<int>& order, std::vector<Eigen::Vector3d>& centroids, int first, int count);

  io::TriangleMesh mesh_;
  bool closed_ = true;
  std::vector<Tri> tris_;                  // in tree order
  std::vector<Node> nodes_;                // nodes_[0] is the root
  Points face_normal_;                     // F x 3 unit (zero if degenerate)
  Points edge_normal_;                     // 3F x 3: row 3 f + e for edge (v_e, v_{e+1}) of face f
  Points vertex_normal_;                   // V x 3 angle-weighted
};

}  // namespace surfsup::sdf
