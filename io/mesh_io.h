#pragma once
// Triangle mesh files: STL, OBJ, PLY (and VTK .vtp for writing, see io/vtk.h).
//
// Writers check the mesh (every face index in [0, V)) and write atomically (temporary + rename);
// an existing file is replaced. Readers return an indexed mesh with faces as stored (their
// orientation is not changed); malformed input throws surfsup::Error naming the file and the
// line (text) or byte offset (binary).
//   STL  write: binary, float32, per-face unit normals (zero for a degenerate face).
//        read:  binary (recognised by its exact size, 84 + 50 n bytes) or ASCII; vertices with
//               identical coordinates are merged, so the result is indexed.
//   OBJ  write: "v x y z" (shortest text that reads back the same double) and "f a b c".
//        read:  v and f lines; face corners as i, i/t, i//n or i/t/n, negative (relative) indices;
//               polygons are fan-triangulated. vt, vn, vp, g, o, s, l, p, usemtl and mtllib lines
//               are ignored; any other statement is an Error.
//   PLY  write: binary_little_endian 1.0, vertex x y z as double, faces as uchar/int lists.
//        read:  ascii or binary_little_endian; vertex x, y, z of any scalar type; face
//               vertex_indices (or vertex_index) lists, fan-triangulated; other elements and
//               properties are skipped.
//   OFF  read:  OFF, COFF, NOFF or CNOFF; "V F E" counts, V vertices (x y z, then normals and
//               colours as the keyword says, unused), F faces "n i_1 .. i_n" (0-based, n in
//               3..1000, fan-triangulated; a colour after the indices is skipped); # comments.
#include <filesystem>
#include <string>
#include <string_view>

#include "io/mesh.h"

namespace surfsup::io {

void write_stl(const std::filesystem::path& path, const TriangleMesh& mesh);
TriangleMesh read_stl(const std::filesystem::path& path);

void write_obj(const std::filesystem::path& path, const TriangleMesh& mesh);
TriangleMesh read_obj(const std::filesystem::path& path);
// The same from OBJ text held in memory (e.g. an archive entry); errors name `where` and the line.
TriangleMesh parse_obj(std::string_view text, const std::string& where);

void write_ply(const std::filesystem::path& path, const TriangleMesh& mesh);
TriangleMesh read_ply(const std::filesystem::path& path);

TriangleMesh read_off(const std::filesystem::path& path);

// By extension, case-insensitive: .stl, .obj, .ply, .off (read only) and .vtp (write only). Error otherwise.
void write_mesh(const std::filesystem::path& path, const TriangleMesh& mesh);
TriangleMesh read_mesh(const std::filesystem::path& path);

// Error "<where>: ..." unless every face index is in [0, V).
void check_mesh(const TriangleMesh& mesh, const std::string& where);

}  // namespace surfsup::io
