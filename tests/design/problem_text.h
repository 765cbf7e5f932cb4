#pragma once
// A valid design problem (the funnel, small) for tests, and a helper that edits one line of it.
#include <filesystem>
#include <string>

#include <fmt/format.h>
#include <unistd.h>

#include <gtest/gtest.h>

namespace surfsup::design::test {

inline std::string base_problem(const std::string& optimizer = "backend = \"nlopt\"\nalgorithm = \"LD_MMA\"\n") {
  return R"(schema_version = 1
name = "toy"
seed = 3

[model]
checkpoint = "none.h5"

[scene]
container = { min = [0.0, 0.0, 0.0], max = [1.0, 1.0, 1.0] }
steps = 10
dt = 0.005
particle_radius = 0.025

[[scene.fluid]]
min = [0.4, 0.4, 0.7]
max = [0.6, 0.6, 0.8]

[design]
surface = { type = "funnel", R = 0.3, H = 0.2, r1 = 0.12, r2 = 0.05, transform = { translate = [0.5, 0.5, 0.3] } }
linear = ["r1 - r2 >= 0.02"]

[[design.parameters]]
name = "r1"
value = 0.12
lower = 0.06
upper = 0.28
scale = 0.1

[[design.parameters]]
name = "r2"
lower = 0.02
upper = 0.2

[objective]
sense = "maximize"

[[objective.terms]]
type = "ground_gaussian"
mean = [0.5, 0.5]
sigma = 0.1
frames = [-1]

[optimizer]
)" + optimizer;
}

// Replaces the first occurrence of `from` in `text` (the test fails if it is absent).
inline std::string edit(std::string text, const std::string& from, const std::string& to) {
  const auto at = text.find(from);
  EXPECT_NE(at, std::string::npos) << "'" << from << "' is not in the problem text";
  if (at != std::string::npos) text.replace(at, from.size(), to);
  return text;
}

// The base problem made small for runs (4 steps, the water inside the funnel's opening, a coarse
// SPH map, light outputs in `dir`, one metric "held").
inline std::string run_problem(const std::filesystem::path& dir, const std::string& optimizer =
                                                 "backend = \"nlopt\"\nalgorithm = \"LD_MMA\"\nmax_evaluations = 3\n[optimizer.options]\nxtol_rel = 1e-12\n") {
  std::string t = test::base_problem(optimizer);
  t = test::edit(t, "steps = 10", "steps = 4");
  t = test::edit(t, "min = [0.4, 0.4, 0.7]\nmax = [0.6, 0.6, 0.8]", "min = [0.42, 0.42, 0.3]\nmax = [0.58, 0.58, 0.45]\nvelocity = [0.0, 0.0, -1.0]");
  // The water starts inside the funnel's opening, where F depends on r1 and r2 (above the flat
  // top, away from the rim, it does not).
  t = test::edit(t, "frames = [-1]", "frames = [2, -1]\nground = 0.3\nband = 0.05\nsoftness = 0.02");
  t = test::edit(t, "particle_radius = 0.025\n", "particle_radius = 0.025\n[scene.sph]\nmap_spacing = 0.05\n");
  t += "\n[output]\ndir = \"" + dir.string() + "\"\npng_frames = 2\nmesh_resolution = 24\n"
       "[[output.metrics]]\nname = \"held\"\ntype = \"box_fraction\"\nmin = [0.2, 0.2, 0.2]\nmax = [0.8, 0.8, 0.45]\n";
  return t;
}

inline std::filesystem::path temp_dir(const std::string& name) {
  const std::filesystem::path d = std::filesystem::temp_directory_path() / fmt::format("surfsup_design_{}_{}", name, ::getpid());
  std::filesystem::remove_all(d);
  return d;
}

}  // namespace surfsup::design::test
