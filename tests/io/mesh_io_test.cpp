#include "io/mesh_io.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <string>

#include "core/atomic_path.h"
#include "tests/io/test_util.h"

namespace surfsup::io {
namespace {

namespace fs = std::filesystem;
using testing::expect_error;
using testing::TempDir;

// A closed octahedron, faces counter-clockwise seen from outside; coordinates that are not
// exact in float, so the STL test sees float rounding.
TriangleMesh octahedron() {
  TriangleMesh m;
  m.vertices = (RowMatrixX3d(6, 3) << 0.1, 0, 0, -0.1, 0, 0, 0, 0.3, 0, 0, -0.3, 0, 0, 0, 0.7, 0, 0, -0.7).finished();
  m.faces = (RowMatrixX3i(8, 3) << 0, 2, 4, 2, 1, 4, 1, 3, 4, 3, 0, 4, 2, 0, 5, 1, 2, 5, 3, 1, 5, 0, 3, 5).finished();
  return m;
}

// Maps each vertex of `got` to the vertex of `want` within `tol` (Error-free: fails the test if
// none), so faces can be compared whatever order a reader numbers the vertices in.
RowMatrixX3i faces_in_reference_numbering(const TriangleMesh& got, const TriangleMesh& want, double tol) {
  std::vector<int> to_want(static_cast<std::size_t>(got.vertices.rows()), -1);
  for (Eigen::Index i = 0; i < got.vertices.rows(); ++i)
    for (Eigen::Index j = 0; j < want.vertices.rows(); ++j)
      if ((got.vertices.row(i) - want.vertices.row(j)).norm() <= tol) to_want[static_cast<std::size_t>(i)] = static_cast<int>(j);
  RowMatrixX3i faces = got.faces;
  for (Eigen::Index f = 0; f < faces.rows(); ++f)
    for (int k = 0; k < 3; ++k) {
      faces(f, k) = to_want[static_cast<std::size_t>(got.faces(f, k))];
      EXPECT_GE(faces(f, k), 0) << "vertex " << got.faces(f, k) << " matches no reference vertex";
    }
  return faces;
}

template <class T>
T get(const std::string& bytes, std::size_t offset) {
  T v;
  std::memcpy(&v, bytes.data() + offset, sizeof(T));
  return v;
}

TEST(MeshIo, BinaryStlRoundTripMergesVerticesAndKeepsTopology) {
  TempDir dir;
  const TriangleMesh m = octahedron();
  write_stl(dir / "o.stl", m);
  const std::string bytes = read_file(dir / "o.stl");
  ASSERT_EQ(bytes.size(), 84u + 50u * 8u);
  EXPECT_EQ(get<std::uint32_t>(bytes, 80), 8u);
  const Eigen::Vector3d n0 = (Eigen::Vector3d(-0.1, 0.3, 0).cross(Eigen::Vector3d(-0.1, 0, 0.7))).normalized();
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(get<float>(bytes, 84 + 4 * k), n0[k], 1e-6);

  const TriangleMesh r = read_stl(dir / "o.stl");
  ASSERT_EQ(r.vertices.rows(), 6);
  ASSERT_EQ(r.faces.rows(), 8);
  EXPECT_EQ(faces_in_reference_numbering(r, m, 1e-7), m.faces);
  for (Eigen::Index i = 0; i < r.vertices.rows(); ++i)
    for (int k = 0; k < 3; ++k)
      EXPECT_EQ(r.vertices(i, k), static_cast<double>(static_cast<float>(r.vertices(i, k))));
}

TEST(MeshIo, AsciiStlIsRead) {
  TempDir dir;
  write_file_atomic(dir / "a.stl",
                    "solid square\n"
                    "  facet normal 0 0 1\n    outer loop\n"
                    "      vertex 0 0 0\n      vertex 1 0 0\n      vertex 1 1 0\n"
                    "    endloop\n  endfacet\n"
                    "  facet normal 0 0 1\n    outer loop\n"
                    "      vertex 0 0 0\n      vertex 1 1 0\n      vertex 0 1 0\n"
                    "    endloop\n  endfacet\n"
                    "endsolid square\n");
  const TriangleMesh r = read_mesh(dir / "a.stl");
  EXPECT_EQ(r.vertices.rows(), 4);
  EXPECT_EQ(r.faces, (RowMatrixX3i(2, 3) << 0, 1, 2, 0, 2, 3).finished());
  EXPECT_EQ(r.vertices.row(3), Eigen::RowVector3d(0, 1, 0));
}

TEST(MeshIo, MalformedStlNamesFileAndLine) {
  TempDir dir;
  write_file_atomic(dir / "bad.stl", "solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 zero\n");
  expect_error([&] { read_stl(dir / "bad.stl"); }, {(dir / "bad.stl").string() + ":4:", "'zero'"});
  write_file_atomic(dir / "short.stl", "solid x\nfacet normal 0 0 1\n");
  expect_error([&] { read_stl(dir / "short.stl"); }, {"short.stl:2:", "'outer'", "end of file"});
  write_file_atomic(dir / "junk.stl", std::string(200, 'x'));
  expect_error([&] { read_stl(dir / "junk.stl"); }, {"junk.stl", "not an STL file", "200 bytes"});
}

TEST(MeshIo, ObjRoundTripIsExact) {
  TempDir dir;
  const TriangleMesh m = octahedron();
  write_obj(dir / "o.obj", m);
  const TriangleMesh r = read_obj(dir / "o.obj");
  EXPECT_EQ(r.vertices, m.vertices);
  EXPECT_EQ(r.faces, m.faces);
}

TEST(MeshIo, ObjFaceFormsPolygonsAndNegativeIndices) {
  TempDir dir;
  write_file_atomic(dir / "q.obj",
                    "# a unit square and a triangle\n"
                    "mtllib x.mtl\no square\n"
                    "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0 1.0\n"
                    "vt 0 0\nvn 0 0 1\ns off\nusemtl red\n"
                    "f 1/1/1 2/1/1 3/1/1 4/1/1\n"
                    "f 1//1 2//1 3//1  # comment\n"
                    "f -4/1 -3/1 -1/1\r\n");
  const TriangleMesh r = read_obj(dir / "q.obj");
  EXPECT_EQ(r.vertices.rows(), 4);
  EXPECT_EQ(r.faces, (RowMatrixX3i(4, 3) << 0, 1, 2, 0, 2, 3, 0, 1, 2, 0, 1, 3).finished());
}

TEST(MeshIo, MalformedObjNamesFileAndLine) {
  TempDir dir;
  const fs::path p = dir / "bad.obj";
  write_file_atomic(p, "v 0 0 0\nv 1 0 0\nv 1 x 0\nf 1 2 3\n");
  expect_error([&] { read_obj(p); }, {p.string() + ":3:", "'x'"});
  write_file_atomic(p, "v 0 0 0\nv 1 0 0\nv 1 1 0\n\nf 1 2 4\n");
  expect_error([&] { read_obj(p); }, {p.string() + ":5:", "index 4", "out of range"});
  write_file_atomic(p, "v 0 0 0\nf\n");
  expect_error([&] { read_obj(p); }, {p.string() + ":2:", "needs vertices"});
  write_file_atomic(p, "v 0 0 0\nf 1 2\n");  // a line's indices are checked too
  expect_error([&] { read_obj(p); }, {p.string() + ":2:", "index 2", "out of range"});
  write_file_atomic(p, "v 0 0 0\ncurv 0 1 1 2\n");
  expect_error([&] { read_obj(p); }, {p.string() + ":2:", "'curv'"});
}

TEST(MeshIo, ObjFacesOfTwoVerticesMakeNoTriangle) {
  const TriangleMesh m = parse_obj("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2\nf 1 2 3\nf 3\n", "lines.obj");
  EXPECT_EQ(m.faces, (RowMatrixX3i(1, 3) << 0, 1, 2).finished());
}

TEST(MeshIo, BinaryPlyRoundTripIsExact) {
  TempDir dir;
  const TriangleMesh m = octahedron();
  write_ply(dir / "o.ply", m);
  EXPECT_EQ(read_file(dir / "o.ply").rfind("ply\nformat binary_little_endian 1.0\n", 0), 0u);
  const TriangleMesh r = read_ply(dir / "o.ply");
  EXPECT_EQ(r.vertices, m.vertices);
  EXPECT_EQ(r.faces, m.faces);
}

TEST(MeshIo, AsciiPlyWithExtraPropertiesAndElements) {
  TempDir dir;
  write_file_atomic(dir / "a.ply",
                    "ply\nformat ascii 1.0\ncomment made by hand\n"
                    "element vertex 4\nproperty float x\nproperty float y\nproperty float z\nproperty uchar red\n"
                    "element face 1\nproperty list uchar int vertex_indices\nproperty int flags\n"
                    "element edge 1\nproperty int vertex1\nproperty int vertex2\n"
                    "end_header\n"
                    "0 0 0 255\n1 0 0 0\n1 1 0.5 0\n0 1 0 0\n"
                    "4 0 1 2 3 7\n"
                    "0 1\n");
  const TriangleMesh r = read_ply(dir / "a.ply");
  EXPECT_EQ(r.vertices.rows(), 4);
  EXPECT_EQ(r.vertices.row(2), Eigen::RowVector3d(1, 1, 0.5));
  EXPECT_EQ(r.faces, (RowMatrixX3i(2, 3) << 0, 1, 2, 0, 2, 3).finished());
}

TEST(MeshIo, BinaryPlyWithFloatVerticesAndOtherTypes) {
  TempDir dir;
  std::string bytes =
      "ply\nformat binary_little_endian 1.0\n"
      "element vertex 3\nproperty float x\nproperty float y\nproperty float z\nproperty short tag\n"
      "element face 1\nproperty list uint8 uint32 vertex_index\n"
      "end_header\n";
  const float xyz[3][3] = {{0, 0, 0}, {1, 0, 0}, {0, 2.5f, 0}};
  for (const auto& v : xyz) {
    bytes.append(reinterpret_cast<const char*>(v), sizeof(v));
    bytes.append(2, '\x7f');
  }
  bytes += '\x03';
  for (std::uint32_t i : {0u, 1u, 2u}) bytes.append(reinterpret_cast<const char*>(&i), 4);
  write_file_atomic(dir / "b.ply", bytes);
  const TriangleMesh r = read_ply(dir / "b.ply");
  EXPECT_EQ(r.vertices, (RowMatrixX3d(3, 3) << 0, 0, 0, 1, 0, 0, 0, 2.5, 0).finished());
  EXPECT_EQ(r.faces, (RowMatrixX3i(1, 3) << 0, 1, 2).finished());

  write_file_atomic(dir / "cut.ply", bytes.substr(0, bytes.size() - 3));
  expect_error([&] { read_ply(dir / "cut.ply"); }, {"cut.ply: byte offset", "unexpected end of file"});
}

TEST(MeshIo, MalformedPlyIsRejected) {
  TempDir dir;
  const fs::path p = dir / "bad.ply";
  write_file_atomic(p, "ply\nformat binary_big_endian 1.0\nend_header\n");
  expect_error([&] { read_ply(p); }, {p.string() + ":2:", "binary_big_endian", "not supported"});
  write_file_atomic(p, "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\n"
                       "element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n3 0 1 2\n");
  expect_error([&] { read_ply(p); }, {p.string(), "vertex index 1", "0 <= index < 1"});
  write_file_atomic(p, "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\n"
                       "end_header\n0 0\n");
  expect_error([&] { read_ply(p); }, {p.string() + ":8:", "end of file"});
  write_file_atomic(p, "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nend_header\n0\n");
  expect_error([&] { read_ply(p); }, {p.string(), "lacks property x, y or z"});
  write_file_atomic(p, "solid\n");
  expect_error([&] { read_ply(p); }, {p.string() + ":1:", "expected 'ply'"});
}

// Every proper prefix of a valid file reads as an Error (or, for OBJ cut at a line end, a
// smaller mesh), never as a crash or another exception.
TEST(MeshIo, PrefixesOfValidFilesAreErrorsOrSmallerMeshes) {
  TempDir dir;
  const TriangleMesh m = octahedron();
  for (const char* name : {"o.stl", "o.ply", "o.obj"}) {
    write_mesh(dir / name, m);
    const std::string bytes = read_file(dir / name);
    const fs::path cut = dir / (std::string("cut") + fs::path(name).extension().string());
    for (std::size_t size = 0; size < bytes.size(); ++size) {
      write_file_atomic(cut, bytes.substr(0, size));
      try {
        const TriangleMesh r = read_mesh(cut);
        EXPECT_EQ(std::string(name), "o.obj") << "prefix of " << size << " bytes read as a mesh";
        EXPECT_LE(r.faces.rows(), m.faces.rows());
      } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find(cut.string()), std::string::npos) << e.what();
      }
    }
  }
}

TEST(MeshIo, OffWithCommentsColoursAndPolygons) {
  TempDir dir;
  const fs::path p = dir / "quad.off";
  // A unit square as one quad (fan-triangulated) and a triangle with a face colour; vertex colours (COFF).
  write_file_atomic(p, "COFF\n# a comment\n5 2 0\n0 0 0 255 0 0 255\n1 0 0 0 255 0 255\n1 1 0 0 0 255 255\n"
                       "0 1 0 9 9 9 255\n0.5 0.5 1 1 1 1 255\n4 0 1 2 3\n3 0 1 4 0.5 0.5 0.5\n");
  const TriangleMesh m = read_mesh(p);
  ASSERT_EQ(m.vertices.rows(), 5);
  ASSERT_EQ(m.faces.rows(), 3);
  EXPECT_EQ(m.faces.row(0), Eigen::RowVector3i(0, 1, 2));
  EXPECT_EQ(m.faces.row(1), Eigen::RowVector3i(0, 2, 3));
  EXPECT_EQ(m.faces.row(2), Eigen::RowVector3i(0, 1, 4));
  EXPECT_EQ(m.vertices(4, 2), 1.0);
  // The octahedron written as plain OFF reads back exactly.
  const TriangleMesh o = octahedron();
  std::string t = fmt::format("OFF\n{} {} 0\n", o.vertices.rows(), o.faces.rows());
  for (Eigen::Index v = 0; v < o.vertices.rows(); ++v) t += fmt::format("{} {} {}\n", o.vertices(v, 0), o.vertices(v, 1), o.vertices(v, 2));
  for (Eigen::Index f = 0; f < o.faces.rows(); ++f) t += fmt::format("3 {} {} {}\n", o.faces(f, 0), o.faces(f, 1), o.faces(f, 2));
  write_file_atomic(p, t);
  const TriangleMesh r = read_off(p);
  EXPECT_EQ(r.vertices, o.vertices);
  EXPECT_EQ(r.faces, o.faces);
}

TEST(MeshIo, MalformedOffNamesFileAndLine) {
  TempDir dir;
  const fs::path p = dir / "bad.off";
  write_file_atomic(p, "PLY\n");
  expect_error([&] { read_off(p); }, {p.string() + ":1:", "not an OFF file"});
  write_file_atomic(p, "OFF\n3 1 0\n0 0 0\n1 nan 0\n0 1 0\n3 0 1 2\n");
  expect_error([&] { read_off(p); }, {p.string() + ":4:", "finite vertex coordinate", "'nan'"});
  write_file_atomic(p, "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n");
  expect_error([&] { read_off(p); }, {p.string() + ":6:", "vertex index", "[0, 2]", "'3'"});
  // Counts larger than the file can hold are refused before anything is allocated (a fuzz finding:
  // a header claiming 33333781 vertices asked for 800 MB).
  write_file_atomic(p, "OFF\n3 2 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n");
  expect_error([&] { read_off(p); }, {"the file ends", "face's vertex count"});
  write_file_atomic(p, "OFF\n3 5 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n");
  expect_error([&] { read_off(p); }, {p.string() + ":2:", "claims 3 vertices and 5 faces", "at least 14 values", "holds 13"});
  write_file_atomic(p, "\003OFF\n033333781 0\n0 0 1\n");
  expect_error([&] { read_off(p); }, {"not an OFF file"});
  write_file_atomic(p, "OFF\n033333781 0 0\n0 0 1\n");
  expect_error([&] { read_off(p); }, {"claims 33333781 vertices and 0 faces", "holds 3"});
  write_file_atomic(p, "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n4 0 1 2\n");
  expect_error([&] { read_off(p); }, {"the file ends", "vertex index"});
  write_file_atomic(p, "OFF\n-3 1 0\n");
  expect_error([&] { read_off(p); }, {p.string() + ":2:", "vertex count"});
  write_file_atomic(p, "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n2 0 1\n");
  expect_error([&] { read_off(p); }, {p.string() + ":6:", "vertex count"});
}

TEST(MeshIo, DispatchOnExtension) {
  TempDir dir;
  const TriangleMesh m = octahedron();
  for (const char* name : {"o.STL", "o.obj", "o.Ply"}) {
    write_mesh(dir / name, m);
    const TriangleMesh r = read_mesh(dir / name);
    EXPECT_EQ(faces_in_reference_numbering(r, m, 1e-7), m.faces) << name;
  }
  write_mesh(dir / "o.vtp", m);
  EXPECT_NE(read_file(dir / "o.vtp").find("NumberOfPolys=\"8\""), std::string::npos);
  expect_error([&] { read_mesh(dir / "o.vtp"); }, {"o.vtp", "'.vtp'"});
  expect_error([&] { write_mesh(dir / "o.off", m); }, {"o.off", "'.off'", ".stl"});
}

TEST(MeshIo, WritersRejectBadIndicesAndWriteNothing) {
  TempDir dir;
  TriangleMesh m = octahedron();
  m.faces(3, 1) = 6;
  for (const char* name : {"x.stl", "x.obj", "x.ply", "x.vtp"}) {
    expect_error([&] { write_mesh(dir / name, m); }, {name, "face 3", "index 6"});
    EXPECT_FALSE(fs::exists(dir / name));
  }
  EXPECT_TRUE(fs::is_empty(dir.path()));
}

}  // namespace
}  // namespace surfsup::io
