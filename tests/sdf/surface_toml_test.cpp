// Surface TOML: every error class names its culprit (file:line:column and key), and the TOML
// written by surface_to_toml rebuilds the same SDF. Shipped surface files all load.
#include <gtest/gtest.h>

#include <filesystem>

#include "core/error.h"
#include "core/atomic_path.h"
#include "core/toml_reader.h"
#include "sdf/surface_toml.h"
#include "sdf_checks.h"

namespace surfsup::sdf {
namespace {

SdfPtr parse_text(const std::string& text) {
  toml::table doc = parse_toml(text, "test.toml");
  TomlReader root(doc, "test.toml", "");
  return parse_surface(root.sub("surface"));
}

std::string error_of(const std::string& text) {
  try {
    parse_text(text);
  } catch (const Error& e) {
    return e.what();
  }
  return "no error";
}

TEST(SurfaceToml, ParsesTheDesignDocExample) {
  SdfPtr s = parse_text(R"(
[surface]
type = "difference"
children = [ { type = "cylinder", radius = 0.3, height = 0.4 },
             { type = "capped_cone", height = 0.4, r_bottom = 0.05, r_top = 0.25 } ]
transform = { translate = [0.5, 0.5, 0.2], rotate_axis_angle = [0, 0, 1, 0.3] }
)");
  EXPECT_EQ(s->type(), "difference");
  EXPECT_EQ(s->num_params(), 5 + 2 + 3);
  Points p(2, 3);
  p << 0.5, 0.5, 0.2, 0.5 + 0.28, 0.5, 0.2;  // in the hole; inside the wall
  Eigen::VectorXd F;
  s->values(p, F);
  EXPECT_GT(F(0), 0.0);
  EXPECT_LT(F(1), 0.0);
}

TEST(SurfaceToml, SyntaxErrorGivesFileLineColumn) {
  std::string m = error_of("[surface]\ntype = \"sphere\"\nradius = = 0.3\n");
  EXPECT_EQ(m.rfind("test.toml:3:", 0), 0u) << m;
}

TEST(SurfaceToml, UnknownKeyIsNamedWithLocation) {
  std::string m = error_of("[surface]\ntype = \"sphere\"\nradius = 0.3\nradiuss = 0.2\n");
  EXPECT_NE(m.find("test.toml:4:1:"), std::string::npos) << m;
  EXPECT_NE(m.find("unknown key 'radiuss'"), std::string::npos) << m;
}

TEST(SurfaceToml, UnknownTypeIsNamed) {
  std::string m = error_of("[surface]\ntype = \"sphear\"\nradius = 0.3\n");
  EXPECT_NE(m.find("unknown surface type 'sphear'"), std::string::npos) << m;
  EXPECT_NE(m.find("test.toml:2:"), std::string::npos) << m;
}

TEST(SurfaceToml, WrongValueTypeIsNamed) {
  std::string m = error_of("[surface]\ntype = \"sphere\"\nradius = \"big\"\n");
  EXPECT_NE(m.find("surface.radius"), std::string::npos) << m;
  EXPECT_NE(m.find("expected a number, got string"), std::string::npos) << m;
}

TEST(SurfaceToml, MissingKeyIsNamed) {
  std::string m = error_of("[surface]\ntype = \"cylinder\"\nradius = 0.3\n");
  EXPECT_NE(m.find("missing key 'height'"), std::string::npos) << m;
}

TEST(SurfaceToml, OutOfRangeValueIsNamedInNestedNode) {
  std::string m = error_of(
      "[surface]\ntype = \"union\"\nchildren = [ { type = \"sphere\", radius = 0.1 },\n"
      "  { type = \"torus\", major_radius = -0.3, minor_radius = 0.1 } ]\n");
  EXPECT_NE(m.find("surface.children[1].major_radius"), std::string::npos) << m;
  EXPECT_NE(m.find("outside the allowed range"), std::string::npos) << m;
  EXPECT_NE(m.find("test.toml:4:"), std::string::npos) << m;
}

TEST(SurfaceToml, ShapeConstraintIsNamedWithNodeLocation) {
  std::string m = error_of("[surface]\ntype = \"funnel\"\nR = 0.3\nH = 0.4\nr1 = 0.1\nr2 = 0.2\n");
  EXPECT_NE(m.find("r2"), std::string::npos) << m;
  EXPECT_EQ(m.rfind("test.toml:", 0), 0u) << m;
}

TEST(SurfaceToml, WrongArrayLengthIsNamed) {
  std::string m = error_of("[surface]\ntype = \"box\"\nsize = [0.1, 0.2]\n");
  EXPECT_NE(m.find("surface.size"), std::string::npos) << m;
  EXPECT_NE(m.find("expected 3 numbers, got 2"), std::string::npos) << m;
}

TEST(SurfaceToml, UnknownTopLevelTableIsAnError) {
  const auto path = std::filesystem::temp_directory_path() / "surfsup_surface_toml_test.toml";
  write_file_atomic(path, "[surface]\ntype = \"sphere\"\nradius = 0.3\n[extra]\nx = 1\n");
  try {
    load_surface_file(path);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("unknown key 'extra'"), std::string::npos) << e.what();
  }
  std::filesystem::remove(path);
}

TEST(SurfaceToml, WrittenTomlRebuildsTheSameSdf) {
  SdfPtr s = parse_text(R"(
[surface]
type = "smooth_union"
k = 0.03
children = [ { type = "funnel", name = "f", R = 0.3, H = 0.4, r1 = 0.2500000000000001, r2 = 0.05, transform = { translate = [0.1, 0.2, 0.3], rotate_axis_angle = [1, 1, 0, 0.123456789], scale = 1.1 } },
             { type = "plane", normal = [0, 0, 1], offset = 0.01 } ]
)");
  SdfPtr t = parse_text(surface_to_toml(*s));
  EXPECT_EQ(s->params().size(), t->params().size());
  EXPECT_EQ(s->param_values(), t->param_values());
  EXPECT_EQ(t->params()[1].name, "f.transform.translate_x");
  Points p = testing::random_points(200, Eigen::Vector3d::Constant(-0.5), Eigen::Vector3d::Constant(0.8), 51);
  Eigen::VectorXd a, b;
  s->values(p, a);
  t->values(p, b);
  EXPECT_EQ(a, b);
}

TEST(SurfaceToml, ShippedSurfaceFilesLoad) {
  int n = 0;
  for (const auto& e : std::filesystem::directory_iterator("problems/surfaces")) {
    if (e.path().extension() != ".toml") continue;
    EXPECT_NO_THROW(load_surface_file(e.path())) << e.path();
    ++n;
  }
  EXPECT_GE(n, 8);
}

}  // namespace
}  // namespace surfsup::sdf

#include "io/mesh_io.h"
#include "sdf/grid_sdf.h"
#include "sdf/marching_cubes.h"
#include "sdf/primitives.h"

namespace surfsup::sdf {
namespace {

TEST(SurfaceToml, MeshNodeBuildsAGridSdfAndRoundTrips) {
  const auto dir = std::filesystem::temp_directory_path() / "surfsup_surface_toml_mesh";
  std::filesystem::create_directories(dir);
  Sphere s(0.2);
  io::write_mesh(dir / "ball.stl", mesh_sdf(s, Eigen::Vector3d::Constant(-0.25), Eigen::Vector3d::Constant(0.25), 48));
  const std::string text =
      "[surface]\ntype = \"mesh\"\nfile = \"ball.stl\"\nresolution = 32\npadding = 0.05\n"
      "transform = { translate = [0.5, 0.5, 0.3] }\n";
  write_file_atomic(dir / "ball.toml", text);
  SdfPtr g = load_surface_file(dir / "ball.toml");
  Points p(2, 3);
  p << 0.5, 0.5, 0.3, 0.5, 0.5, 0.6;
  Eigen::VectorXd F;
  g->values(p, F);
  EXPECT_NEAR(F(0), -0.2, 0.02);  // within a cell (0.55 / 32) of the sphere's SDF
  EXPECT_NEAR(F(1), 0.1, 0.02);
  // The TOML form names the resolved mesh file and rebuilds the same values.
  write_file_atomic(dir / "again.toml", surface_to_toml(*g));
  Eigen::VectorXd F2;
  load_surface_file(dir / "again.toml")->values(p, F2);
  EXPECT_EQ(F, F2);
  // A missing file is named.
  write_file_atomic(dir / "bad.toml", "[surface]\ntype = \"mesh\"\nfile = \"nope.stl\"\n");
  try {
    load_surface_file(dir / "bad.toml");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("nope.stl"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("bad.toml:3:"), std::string::npos) << e.what();
  }
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace surfsup::sdf
