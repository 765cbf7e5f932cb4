#pragma once
// Topology and size of a triangle mesh: whether it is closed and consistently oriented, its
// enclosed volume (divergence theorem; positive for outward-facing triangles) and area.
#include "io/mesh.h"

namespace surfsup::io {

struct MeshStats {
  long vertices = 0;
  long faces = 0;
  long edges = 0;             // undirected
  long boundary_edges = 0;    // used by one face
  long nonmanifold_edges = 0; // used by more than two faces
  long misoriented_edges = 0; // used twice in the same direction
  double area = 0.0;          // m^2
  double volume = 0.0;        // m^3, signed
  // Every edge shared by exactly two faces, once in each direction.
  bool closed_and_oriented() const {
    return boundary_edges == 0 && nonmanifold_edges == 0 && misoriented_edges == 0;
  }
  long euler_characteristic() const { return vertices - edges + faces; }
};

MeshStats mesh_stats(const TriangleMesh& mesh);

}  // namespace surfsup::io
