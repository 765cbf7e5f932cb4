// Scene files: the shipped scenes load, errors name file:line:column and key; trajectories
// round-trip through HDF5 with their surface description and diagnostics.
#include <gtest/gtest.h>

#include <filesystem>

#include "core/atomic_path.h"
#include "core/error.h"
#include "core/toml_reader.h"
#include "sdf/surface_toml.h"
#include "sph/scene.h"
#include "sph/trajectory.h"

namespace surfsup::sph {
namespace {
namespace fs = std::filesystem;

std::string error_of(const std::string& text) {
  try {
    parse_scene(parse_toml(text, "scene.toml"), "scene.toml");
  } catch (const Error& e) {
    return e.what();
  }
  return "no error";
}

const char* kScene = R"(
[container]
min = [0, 0, 0]
max = [0.5, 0.5, 1.0]
[[fluid]]
min = [0.1, 0.1, 0.4]
max = [0.4, 0.4, 0.7]
velocity = [0.1, 0, 0]
[surface]
type = "sphere"
radius = 0.1
transform = { translate = [0.25, 0.25, 0.15] }
[simulation]
duration = 0.05
)";

TEST(Scene, ParsesBlocksSurfacesAndDefaults) {
  const Scene s = parse_scene(parse_toml(kScene, "scene.toml"), "scene.toml");
  EXPECT_EQ(s.num_frames(), 10);
  ASSERT_EQ(s.surfaces.size(), 1u);
  EXPECT_EQ(s.surfaces[0]->type(), "sphere");
  Positions x, v;
  s.initial_state(x, v);
  EXPECT_EQ(x.rows(), 5 * 5 * 5);
  EXPECT_DOUBLE_EQ(v(0, 0), 0.1);
  EXPECT_DOUBLE_EQ(s.settings.particle_radius, 0.025);
}

TEST(Scene, ErrorsNameTheKey) {
  std::string text = kScene;
  EXPECT_NE(error_of(text + "bogus = 1\n").find("unknown key 'bogus'"), std::string::npos);
  std::string bad = text;
  bad.replace(bad.find("duration = 0.05"), 15, "duration = 0.0512");
  EXPECT_NE(error_of(bad).find("simulation.duration"), std::string::npos) << error_of(bad);
  bad = text;
  bad.replace(bad.find("radius = 0.1"), 12, "radius = -1");
  EXPECT_NE(error_of(bad).find("surface.radius"), std::string::npos) << error_of(bad);
  EXPECT_EQ(error_of(bad).rfind("scene.toml:", 0), 0u);
}

TEST(Scene, BoundaryModelIsReadAndABadOneNamed) {
  EXPECT_EQ(parse_scene(parse_toml(kScene, "scene.toml"), "scene.toml").settings.boundary_model, BoundaryModel::kSample);
  const std::string text = std::string(kScene) + "boundary = \"integral\"\n";
  EXPECT_EQ(parse_scene(parse_toml(text, "scene.toml"), "scene.toml").settings.boundary_model, BoundaryModel::kIntegral);
  const std::string e = error_of(std::string(kScene) + "boundary = \"grown\"\n");
  EXPECT_EQ(e.rfind("scene.toml:15:", 0), 0u) << e;
  EXPECT_NE(e.find("simulation.boundary: unknown boundary model \"grown\" (sample or integral)"), std::string::npos) << e;
}

TEST(Scene, ShippedScenesLoad) {
  int n = 0;
  for (const auto& e : fs::directory_iterator("problems/scenes")) {
    if (e.path().extension() != ".toml") continue;
    EXPECT_NO_THROW(load_scene(e.path())) << e.path();
    ++n;
  }
  EXPECT_GE(n, 2);
}

TEST(Trajectory, RoundTripsThroughHdf5) {
  const Scene s = parse_scene(parse_toml(kScene, "scene.toml"), "scene.toml");
  Positions x, v;
  s.initial_state(x, v);
  Solver solver(s.settings, s.container, s.surfaces, x, v);
  Scene seeded = s;
  seeded.seed = 42;
  Trajectory t = start_trajectory(seeded, solver);
  for (int f = 0; f < 3; ++f) t.append(solver, solver.step_frame());
  const fs::path path = fs::temp_directory_path() / "surfsup_trajectory_test.h5";
  write_trajectory(path, t);
  const Trajectory r = read_trajectory(path);
  EXPECT_EQ(r.num_frames(), 4);
  EXPECT_EQ(r.num_particles(), x.rows());
  EXPECT_EQ(r.positions.data, t.positions.data);
  EXPECT_EQ(r.times, t.times);
  EXPECT_EQ(r.steps, t.steps);
  EXPECT_EQ(r.seed, 42);
  EXPECT_EQ(r.surface_toml, t.surface_toml);
  EXPECT_DOUBLE_EQ(r.settings.particle_radius, 0.025);
  EXPECT_EQ(r.settings.boundary_model, s.settings.boundary_model);
  // The stored surface rebuilds the same SDF.
  toml::table doc = parse_toml(r.surface_toml, "stored");
  sdf::SdfPtr rebuilt = sdf::parse_surface(TomlReader(doc, "stored", "").sub("surface"));
  EXPECT_EQ(rebuilt->param_values(), s.surfaces[0]->param_values());
  fs::remove(path);
}

// Limits before work: a scene that would not fit in memory is refused when read, with the
// estimate; the same scene fits a machine with enough memory (SURFSUP_MEMORY_BYTES stands in
// for the machine's).
TEST(Scene, OneThatWouldNotFitInMemoryIsRefusedWhenRead) {
  // 5^3 = 125 particles (a 0.3 m block at r = 0.025: round(6) - 1 = 5 per axis), 10 frames:
  // 125 * (2048 + 11 * 12) = 272,500 B.
  ::setenv("SURFSUP_MEMORY_BYTES", "272000", 1);
  const std::string e = error_of(kScene);
  ::setenv("SURFSUP_MEMORY_BYTES", "273000", 1);
  const std::string ok = error_of(kScene);
  ::unsetenv("SURFSUP_MEMORY_BYTES");
  EXPECT_NE(e.find("scene.toml: the simulation needs about 0.000254 GiB of memory (125 particles for 10 frames"),
            std::string::npos) << e;
  EXPECT_NE(e.find("this machine has 0.0 GiB"), std::string::npos) << e;
  EXPECT_EQ(ok, "no error");
  // 1e9 frames of a single block are refused whatever the memory.
  std::string longer = kScene;
  longer.replace(longer.find("duration = 0.05"), 15, "duration = 1e6\ndt = 1e-5");
  ::setenv("SURFSUP_MEMORY_BYTES", "1e18", 1);
  const std::string e2 = error_of(longer);
  ::unsetenv("SURFSUP_MEMORY_BYTES");
  EXPECT_NE(e2.find("frames (at most 1e9)"), std::string::npos) << e2;
}

}  // namespace
}  // namespace surfsup::sph
