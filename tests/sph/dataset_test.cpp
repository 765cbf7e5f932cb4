// Dataset generation: scenes are drawn deterministically per (seed, split, index) and lie inside
// the container; a run writes every scene and an index with statistics, and a second run resumes
// (skips what exists) and regenerates a removed scene identically.
#include <gtest/gtest.h>

#include <filesystem>

#include "core/atomic_path.h"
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

}  // namespace
}  // namespace surfsup::sph
