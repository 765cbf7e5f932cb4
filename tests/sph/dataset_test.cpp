// Dataset generation: scenes are drawn deterministically per (seed, split, index) and lie inside
// the container; a run writes every scene and an index with statistics, and a second run resumes
// (skips what exists) and regenerates a removed scene identically.
#include <gtest/gtest.h>

#include <filesystem>

#include <fmt/format.h>

#include "core/atomic_path.h"
#include "core/error.h"
#include "sph/dataset.h"
#include "sph/trajectory.h"

namespace surfsup::sph {
namespace {
namespace fs = std::filesystem;

TEST(Dataset, ScenesAreDeterministicDistinctAndInsideTheContainer) {
  const fs::path recipe = "problems/datasets/primshapes.toml";
  const Scene a = draw_scene(recipe, "train", 3), b = draw_scene(recipe, "train", 3), c = draw_scene(recipe, "train", 4);
  EXPECT_EQ(a.surfaces[0]->param_values(), b.surfaces[0]->param_values());
  EXPECT_EQ(a.fluid[0].lo, b.fluid[0].lo);
  EXPECT_NE(a.fluid[0].lo, c.fluid[0].lo);
  EXPECT_NE(draw_scene(recipe, "test", 3).fluid[0].lo, a.fluid[0].lo);  // splits draw different scenes
  for (int i = 0; i < 30; ++i) {
    const Scene s = draw_scene(recipe, "train", i);
    EXPECT_TRUE((s.fluid[0].lo.array() >= s.container.lo.array()).all() && (s.fluid[0].hi.array() <= s.container.hi.array()).all());
    // The block starts above the surface.
    EXPECT_GT(s.fluid[0].lo.z(), s.surfaces[0]->bounds().hi.z());
  }
}

TEST(Dataset, FilesKindTakesTheObjectsInTurnUprightOnTheFloor) {
  const fs::path dir = fs::temp_directory_path() / "surfsup_dataset_files_test";
  fs::remove_all(dir);
  fs::create_directories(dir);
  write_file_atomic(dir / "ball.toml", "[surface]\ntype = \"sphere\"\nradius = 0.12\n");
  write_file_atomic(dir / "slab.toml", "[surface]\ntype = \"box\"\nsize = [0.3, 0.2, 0.1]\n");
  std::string text = read_file("problems/datasets/tiny.toml");
  const auto at = text.find("[surface]");
  ASSERT_NE(at, std::string::npos);
  text = text.substr(0, at) + fmt::format("[surface]\nkind = \"files\"\nfiles = [\"{}\", \"{}\"]\nposition_min = [0.4, 0.4, 0.5]\n"
                                          "position_max = [0.6, 0.6, 0.5]\non_floor = true\n",
                                          (dir / "ball.toml").string(), (dir / "slab.toml").string());
  write_file_atomic(dir / "recipe.toml", text);
  for (int i = 0; i < 4; ++i) {
    const Scene s = draw_scene(dir / "recipe.toml", "train", i);
    ASSERT_EQ(s.surfaces.size(), 1u);
    const sdf::Aabb b = s.surfaces[0]->bounds();
    EXPECT_NEAR(b.lo.z(), s.container.lo.z(), 1e-12) << "scene " << i;  // resting on the floor
    EXPECT_NEAR(b.hi.z() - b.lo.z(), i % 2 ? 0.1 : 0.24, 1e-12) << "scene " << i;  // ball, slab, ball, slab; upright
    EXPECT_GT(s.fluid[0].lo.z(), b.hi.z());
  }
  // A missing file is named at the key.
  std::string bad = text;
  bad.replace(bad.find("slab.toml"), 9, "none.toml");
  write_file_atomic(dir / "bad.toml", bad);
  try {
    draw_scene(dir / "bad.toml", "train", 0);
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("surface.files"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("none.toml"), std::string::npos) << e.what();
  }
  fs::remove_all(dir);
}

TEST(Dataset, GeneratesResumesAndRegeneratesIdentically) {
  const fs::path dir = fs::temp_directory_path() / "surfsup_dataset_test";
  fs::remove_all(dir);
  std::string text = read_file("problems/datasets/tiny.toml");
  auto replace = [&](const std::string& from, const std::string& to) {
    const auto at = text.find(from);
    ASSERT_NE(at, std::string::npos) << from;
    text.replace(at, from.size(), to);
  };
  replace("output = \"data/tiny\"", "output = \"" + (dir / "out").string() + "\"");
  replace("splits = { train = 4, valid = 1, test = 1 }", "splits = { train = 2, test = 1 }");
  write_file_atomic(dir / "recipe.toml", text);
  GenerateSummary s = generate_dataset(dir / "recipe.toml", {});
  EXPECT_EQ(s.generated, 3);
  EXPECT_EQ(s.failed, 0);
  EXPECT_TRUE(fs::exists(dir / "out" / "index.json"));
  const std::string index = read_file(dir / "out" / "index.json");
  EXPECT_NE(index.find("\"velocity\""), std::string::npos);
  EXPECT_NE(index.find("train/00001.h5"), std::string::npos);
  const Trajectory first = read_trajectory(dir / "out" / "train" / "00001.h5");
  EXPECT_EQ(first.num_frames(), 61);
  EXPECT_FALSE(first.surface_toml.empty());

  s = generate_dataset(dir / "recipe.toml", {});
  EXPECT_EQ(s.generated, 0);
  EXPECT_EQ(s.skipped, 3);
  fs::remove(dir / "out" / "train" / "00001.h5");
  s = generate_dataset(dir / "recipe.toml", {});
  EXPECT_EQ(s.generated, 1);
  EXPECT_EQ(read_trajectory(dir / "out" / "train" / "00001.h5").positions.data, first.positions.data);
  fs::remove_all(dir);
}

// The recipe as it stood before the v2 keys (primshapes.toml of the twelfth session, fluid table).
std::string v1_recipe(const fs::path& dir) {
  std::string text = read_file("problems/datasets/primshapes.toml");
  const auto a = text.find("[fluid]"), b = text.find("[surface]");
  text.replace(a, b - a,
               "[fluid]\nsize_min = [0.25, 0.25, 0.2]\nsize_max = [0.45, 0.45, 0.4]\nbottom = [1.0, 1.3]\noffset = 0.1\n\n");
  write_file_atomic(dir / "v1.toml", text);
  return (dir / "v1.toml").string();
}

TEST(Dataset, RecipeWithoutTheV2KeysDrawsTheScenesItDrewBefore) {
  const fs::path dir = fs::temp_directory_path() / "surfsup_dataset_v1";
  fs::create_directories(dir);
  const std::string recipe = v1_recipe(dir);
  // Values drawn by the previous binary (commit 922009a) for train 0 and test 7.
  const Scene a = draw_scene(recipe, "train", 0), b = draw_scene(recipe, "test", 7);
  ASSERT_EQ(a.fluid.size(), 1u);
  EXPECT_EQ(a.fluid[0].lo, Eigen::Vector3d(0.36554710220109726, 0.26384326250168982, 1.0836272000981733));
  EXPECT_EQ(a.fluid[0].hi, Eigen::Vector3d(0.64286060105088727, 0.66240803479222654, 1.4761925562358393));
  EXPECT_EQ(b.fluid[0].lo, Eigen::Vector3d(0.39257160155231385, 0.28655954741924172, 1.2092891979987941));
  EXPECT_EQ(a.fluid[0].velocity, Eigen::Vector3d::Zero());
  // The shipped primshapes test split overrides the broadened [fluid] with the same v1 keys (and
  // zero velocity): its test scenes are the v1 ones.
  const Scene c = draw_scene("problems/datasets/primshapes.toml", "test", 7);
  EXPECT_EQ(c.fluid[0].lo, b.fluid[0].lo);
  EXPECT_EQ(c.fluid[0].velocity, Eigen::Vector3d::Zero());
  fs::remove_all(dir);
}

TEST(Dataset, BroadenedKeysDrawMovingBlocksAboveTheSurfaceThatDoNotOverlap) {
  const fs::path recipe = "problems/datasets/drops.toml";
  int several = 0, moving = 0;
  for (int i = 0; i < 40; ++i) {
    const Scene s = draw_scene(recipe, "test", i);
    ASSERT_GE(s.fluid.size(), 1u);
    ASSERT_LE(s.fluid.size(), 3u);
    several += s.fluid.size() > 1;
    const double top = s.surfaces[0]->bounds().hi.z();
    for (std::size_t k = 0; k < s.fluid.size(); ++k) {
      const FluidBlock& f = s.fluid[k];
      EXPECT_GE(f.lo.z(), std::min(top + 0.1, s.container.hi.z() - 0.05 - (f.hi.z() - f.lo.z())) - 1e-12) << i;
      EXPECT_TRUE((f.velocity.array() >= Eigen::Array3d(-1, -1, -2)).all() && (f.velocity.array() <= Eigen::Array3d(1, 1, 0.5)).all());
      moving += f.velocity.norm() > 0.0;
      for (std::size_t m = 0; m < k; ++m)
        EXPECT_FALSE(((f.lo.array() < s.fluid[m].hi.array()) && (s.fluid[m].lo.array() < f.hi.array())).all())
            << "scene " << i << ": blocks " << m << " and " << k << " overlap";
    }
  }
  EXPECT_GT(several, 10);
  EXPECT_GT(moving, 30);
}

TEST(Dataset, BadFluidRangesNameFileLineColumnAndKey) {
  const fs::path dir = fs::temp_directory_path() / "surfsup_dataset_bad";
  fs::create_directories(dir);
  const std::string base = read_file("problems/datasets/drops.toml");
  auto error_of = [&](const std::string& from, const std::string& to) {
    std::string text = base;
    const auto at = text.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    text.replace(at, from.size(), to);
    write_file_atomic(dir / "bad.toml", text);
    try {
      draw_scene(dir / "bad.toml", "test", 0);
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  const std::string where = (dir / "bad.toml").string() + ":";
  std::string e = error_of("velocity_max = [1.0, 1.0, 0.5]", "velocity_max = [1.0, -2.0, 0.5]");
  EXPECT_EQ(e.rfind(where, 0), 0u) << e;
  EXPECT_NE(e.find("fluid.velocity_max"), std::string::npos) << e;
  e = error_of("height_above = [0.1, 1.0]", "height_above = [1.0, 0.1]");
  EXPECT_NE(e.find("fluid.height_above"), std::string::npos) << e;
  e = error_of("blocks = [1, 3]", "blocks = [0, 3]");
  EXPECT_NE(e.find("fluid.blocks"), std::string::npos) << e;
  e = error_of("blocks = [1, 3]", "blocks = [1, 3]\nbottom = [1.0, 1.3]");
  EXPECT_NE(e.find("not both"), std::string::npos) << e;
  e = error_of("velocity_min = [-1.0, -1.0, -2.0]\n", "");
  EXPECT_NE(e.find("both velocity_min and velocity_max"), std::string::npos) << e;
  fs::remove_all(dir);
}

}  // namespace
}  // namespace surfsup::sph
