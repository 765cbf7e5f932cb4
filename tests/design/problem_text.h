#pragma once
// A valid design problem (the funnel, small) for tests, and a helper that edits one line of it.
#include <string>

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

}  // namespace surfsup::design::test
