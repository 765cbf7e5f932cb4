#pragma once
// Sweet Home 3D furniture libraries (.sh3f, e.g. Debian's sweethome3d-furniture): a ZIP archive
// whose PluginFurnitureCatalog.properties lists pieces as indexed keys (name#3=Chair,
// model#3=/dir/chair.obj, width#3=45.5, ...) and whose OBJ models they name.
//
// A piece's geometry, as Sweet Home 3D places it: the OBJ's vertices are rotated by modelRotation
// (9 numbers, the 3 x 3 matrix row by row; identity if absent), then the rotated bounding box is
// scaled, per axis, to width (x), height (y, Sweet Home 3D's up axis) and depth (z), in centimetres.
// furniture_mesh returns it in surfsup's frame: metres, z up, by the proper rotation
// (x, y, z) -> (x, -z, y) (so nothing is mirrored and inside stays inside), the footprint centred
// on x = y = 0 and the lowest point at z = 0. Faces keep the OBJ's order and orientation (these
// models are often open and multi-part: take their sign from winding numbers).
#include <map>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "io/mesh.h"

namespace surfsup::io {

class ZipArchive;

struct FurniturePiece {
  int index = 0;             // the catalogue's #N
  std::string library;       // the archive's file name without extension (e.g. "BlendSwap-CC-0")
  std::string id, name, category, creator, tags;
  std::string model;         // the OBJ's entry in the archive, without the leading '/'
  Eigen::Vector3d size_cm = Eigen::Vector3d::Zero();  // width (x), depth (y), height (z) in surfsup's axes, > 0
  Eigen::Matrix3d model_rotation = Eigen::Matrix3d::Identity();
  // Every key of the piece (without "#N"), as the catalogue gives them.
  std::map<std::string, std::string> keys;
};

// The pieces of a library, in index order. Only pieces whose model is an OBJ file are listed (the
// format also allows other model formats, which surfsup does not read). Throws Error naming the
// archive, the key and the value for a piece with a malformed size or modelRotation, a missing
// model entry, or no catalogue.
std::vector<FurniturePiece> read_furniture_catalog(const ZipArchive& archive);

// The piece's mesh in surfsup's frame (above). Throws Error naming the archive and the entry for
// a malformed OBJ or one without faces.
TriangleMesh furniture_mesh(const ZipArchive& archive, const FurniturePiece& piece);

// The library's licence as its LICENSE.TXT names it: the first line that mentions "Creative
// Commons" with the licence's address after it if one follows (e.g. "Creative Commons
// Attribution 3.0 license: http://creativecommons.org/licenses/by/3.0/"); the file's first
// non-blank line if none does; empty if there is no LICENSE.TXT.
std::string furniture_library_licence(const ZipArchive& archive);

}  // namespace surfsup::io
