#include "io/furniture_catalog.h"

#include <gtest/gtest.h>

#include "core/error.h"
#include "io/mesh_stats.h"
#include "io/zip_archive.h"
#include "tests/io/test_util.h"
#include "tests/io/zip_fixture.h"

namespace surfsup::io {
namespace {
namespace fs = std::filesystem;

// An axis-aligned box [0, a] x [0, b] x [0, c] as OBJ text, faces counter-clockwise seen from outside.
std::string box_obj(double a, double b, double c) {
  std::string s = "# box\nmtllib box.mtl\no box\n";
  for (int i = 0; i < 8; ++i) s += fmt::format("v {} {} {}\n", (i & 1) * a, (i >> 1 & 1) * b, (i >> 2 & 1) * c);
  s += "usemtl wood\n";
  // Quads of the cube with corners numbered x + 2y + 4z (1-based in OBJ), outward.
  for (const char* f : {"f 1 3 4 2", "f 5 6 8 7", "f 1 2 6 5", "f 3 7 8 4", "f 1 5 7 3", "f 2 4 8 6"}) s += std::string(f) + "\n";
  return s;
}

using testing::expect_error;

// A library in `dir` with this catalogue and these entries.
fs::path library(const testing::TempDir& dir, const std::string& name, const std::string& catalogue,
                 const std::vector<test::ZipEntry>& more = {}) {
  std::vector<test::ZipEntry> entries = {{"PluginFurnitureCatalog.properties", catalogue, true}};
  entries.insert(entries.end(), more.begin(), more.end());
  test::write_zip(dir / name, entries);
  return dir / name;
}

const char* kCatalogue =
    "id=Test#lib\n"
    "name#1=Chair\ncategory#1=Living room\ncreator#1=Someone\nmodel#1=/lib/chair/chair.obj\n"
    "width#1=50\ndepth#1=60\nheight#1=120\n"
    "modelRotation#1=1 0 0 0 0 1 0 -1 0\n"
    "name#2=Stool\nmodel#2=/lib/stool/stool.obj\nwidth#2=30\ndepth#2=30\nheight#2=45\n"
    "name#3=Lamp\nmodel#3=/lib/lamp/lamp.3ds\nwidth#3=10\ndepth#3=10\nheight#3=10\n";

TEST(FurnitureCatalog, ListsTheObjPiecesWithTheirKeys) {
  const testing::TempDir dir;
  const fs::path p = library(dir, "Test-Lib.sh3f", kCatalogue,
                             {{"lib/chair/chair.obj", box_obj(2, 4, 1)}, {"lib/stool/stool.obj", box_obj(1, 3, 1)},
                              {"LICENSE.TXT", "LICENSE\n\nThis file is under the Creative Commons Attribution 3.0\nlicense:\n\n"
                                              "http://creativecommons.org/licenses/by/3.0/\n"}});
  const ZipArchive z(p);
  const std::vector<FurniturePiece> pieces = read_furniture_catalog(z);
  ASSERT_EQ(pieces.size(), 2u);  // the .3ds lamp is not listed
  EXPECT_EQ(pieces[0].index, 1);
  EXPECT_EQ(pieces[0].library, "Test-Lib");
  EXPECT_EQ(pieces[0].name, "Chair");
  EXPECT_EQ(pieces[0].creator, "Someone");
  EXPECT_EQ(pieces[0].category, "Living room");
  EXPECT_EQ(pieces[0].model, "lib/chair/chair.obj");
  EXPECT_EQ(pieces[0].size_cm, Eigen::Vector3d(50, 60, 120));
  EXPECT_EQ(pieces[0].model_rotation.row(2), Eigen::RowVector3d(0, -1, 0));
  EXPECT_EQ(pieces[1].model_rotation, Eigen::Matrix3d::Identity());
  EXPECT_EQ(furniture_library_licence(z),
            "Creative Commons Attribution 3.0 license: http://creativecommons.org/licenses/by/3.0/");
}

// The chair's OBJ is authored z-up (2 x 4 x 1); its modelRotation turns it y-up as Sweet Home 3D
// expects, and furniture_mesh brings it back z-up at the catalogue's size: x 0.5, y 0.6, z 1.2 m,
// centred on x = y = 0, on the floor, not mirrored (the volume stays positive).
TEST(FurnitureCatalog, PlacesAPieceAsSweetHome3dDoesInSurfsupsFrame) {
  const testing::TempDir dir;
  const fs::path p = library(dir, "Place.sh3f", kCatalogue,
                             {{"lib/chair/chair.obj", box_obj(2, 4, 1)}, {"lib/stool/stool.obj", box_obj(1, 3, 1)}});
  const ZipArchive z(p);
  const std::vector<FurniturePiece> pieces = read_furniture_catalog(z);
  for (const FurniturePiece& piece : pieces) {
    const TriangleMesh m = furniture_mesh(z, piece);
    const Eigen::RowVector3d lo = m.vertices.colwise().minCoeff(), hi = m.vertices.colwise().maxCoeff();
    const Eigen::RowVector3d want = piece.size_cm.transpose() / 100;
    EXPECT_LT((hi - lo - want).cwiseAbs().maxCoeff(), 1e-12) << piece.name;
    EXPECT_LT((lo.head<2>() + hi.head<2>()).cwiseAbs().maxCoeff(), 1e-12) << piece.name;
    EXPECT_EQ(lo[2], 0.0) << piece.name;
    EXPECT_NEAR(mesh_stats(m).volume, want.prod(), 1e-12) << piece.name;
  }
  // Where the chair's corners go: OBJ (x, y, z) -> rotated (x, z, -y) in Sweet Home 3D's y-up
  // frame -> (x, y, z) again in surfsup's (the rotation undone): its top (OBJ z = 1) is on top,
  // its far side (OBJ y = 4) at +y. The stool, authored y-up, stands on its OBJ y axis.
  const TriangleMesh chair = furniture_mesh(z, pieces[0]);
  EXPECT_NEAR(chair.vertices(4, 2), 1.2, 1e-12);   // OBJ (0, 0, 1)
  EXPECT_NEAR(chair.vertices(0, 2), 0.0, 1e-12);   // OBJ (0, 0, 0)
  EXPECT_NEAR(chair.vertices(2, 1), 0.3, 1e-12);   // OBJ (0, 4, 0)
  EXPECT_NEAR(chair.vertices(1, 0), 0.25, 1e-12);  // OBJ (2, 0, 0)
  const TriangleMesh stool = furniture_mesh(z, pieces[1]);
  EXPECT_NEAR(stool.vertices(2, 2), 0.45, 1e-12);  // OBJ (0, 3, 0): up
  EXPECT_NEAR(stool.vertices(4, 1), -0.15, 1e-12); // OBJ (0, 0, 1): Sweet Home 3D's depth z, surfsup's -y
}

TEST(FurnitureCatalog, ErrorsNameTheArchiveTheKeyAndTheValue) {
  const testing::TempDir dir;
  const auto catalogue_of = [&](const std::string& name, const std::string& text, const std::vector<test::ZipEntry>& more = {}) {
    return read_furniture_catalog(ZipArchive(library(dir, name, text, more)));
  };
  expect_error([&] { catalogue_of("BadWidth.sh3f", "name#4=Chair\nmodel#4=/c.obj\nwidth#4=wide\ndepth#4=1\nheight#4=1\n", {{"c.obj", box_obj(1, 1, 1)}}); },
               {"BadWidth.sh3f:PluginFurnitureCatalog.properties: width#4 = 'wide': expected one positive number"});
  expect_error([&] { catalogue_of("Missing.sh3f", "name#2=Chair\nmodel#2=/gone.obj\nwidth#2=1\ndepth#2=1\nheight#2=1\n"); },
               {"model#2 = '/gone.obj': no such entry in the archive"});
  expect_error(
      [&] {
        catalogue_of("Rot.sh3f", "name#1=C\nmodel#1=/c.obj\nwidth#1=1\ndepth#1=1\nheight#1=1\nmodelRotation#1=2 0 0 0 1 0 0 0 1\n",
                     {{"c.obj", box_obj(1, 1, 1)}});
      },
      {"modelRotation#1 = '2 0 0 0 1 0 0 0 1': not a rotation"});
  test::write_zip(dir / "Plain.zip", {{"readme.txt", "hi"}});
  expect_error([&] { read_furniture_catalog(ZipArchive(dir / "Plain.zip")); }, {"not a Sweet Home 3D furniture library"});
  expect_error(
      [&] {
        const ZipArchive z(library(dir, "BadObj.sh3f", "name#1=C\nmodel#1=/c.obj\nwidth#1=1\ndepth#1=1\nheight#1=1\n",
                                   {{"c.obj", "v 0 0 0\nv 1 0 0\nf 1 2 3\n"}}));
        furniture_mesh(z, read_furniture_catalog(z)[0]);
      },
      {"BadObj.sh3f:c.obj:3: vertex index 3 is out of range"});
}

}  // namespace
}  // namespace surfsup::io
