// mesh_stats: closedness, orientation, Euler characteristic, area and volume of small meshes.
#include <gtest/gtest.h>

#include "io/mesh_stats.h"

namespace surfsup::io {
namespace {

// Unit cube [0,1]^3, 12 triangles, counter-clockwise seen from outside.
TriangleMesh unit_cube() {
  TriangleMesh m;
  m.vertices.resize(8, 3);
  for (int i = 0; i < 8; ++i) m.vertices.row(i) << (i & 1), (i >> 1 & 1), (i >> 2 & 1);
  m.faces.resize(12, 3);
  m.faces << 0, 2, 1, 1, 2, 3,  // z = 0 (normal -z)
      4, 5, 6, 5, 7, 6,         // z = 1
      0, 1, 4, 1, 5, 4,         // y = 0
      2, 6, 3, 3, 6, 7,         // y = 1
      0, 4, 2, 2, 4, 6,         // x = 0
      1, 3, 5, 3, 7, 5;         // x = 1
  return m;
}

TEST(MeshStats, ClosedCubeHasUnitVolumeAreaSixAndEulerTwo) {
  const MeshStats s = mesh_stats(unit_cube());
  EXPECT_TRUE(s.closed_and_oriented());
  EXPECT_EQ(s.edges, 18);
  EXPECT_EQ(s.euler_characteristic(), 2);
  EXPECT_NEAR(s.volume, 1.0, 1e-15);
  EXPECT_NEAR(s.area, 6.0, 1e-15);
}

TEST(MeshStats, MissingFaceGivesBoundaryEdges) {
  TriangleMesh m = unit_cube();
  m.faces.conservativeResize(11, 3);
  const MeshStats s = mesh_stats(m);
  EXPECT_FALSE(s.closed_and_oriented());
  EXPECT_EQ(s.boundary_edges, 3);
}

TEST(MeshStats, FlippedFaceGivesMisorientedEdges) {
  TriangleMesh m = unit_cube();
  std::swap(m.faces(0, 1), m.faces(0, 2));
  const MeshStats s = mesh_stats(m);
  EXPECT_FALSE(s.closed_and_oriented());
  EXPECT_EQ(s.misoriented_edges, 3);
  EXPECT_EQ(s.boundary_edges, 0);
}

TEST(MeshStats, ThirdFaceOnAnEdgeIsNonManifold) {
  TriangleMesh m = unit_cube();
  m.faces.conservativeResize(13, 3);
  m.faces.row(12) << 0, 1, 7;
  EXPECT_GT(mesh_stats(m).nonmanifold_edges, 0);
}

}  // namespace
}  // namespace surfsup::io
