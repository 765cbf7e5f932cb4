// `surfsup landscape --grid` specs (design/landscape.h) against a two-parameter problem.
#include <string>

#include "design/landscape.h"
#include "design/optimizers.h"
#include "tests/fuzz/fuzz_input.h"

namespace {
const char* kProblem = R"(schema_version = 1
name = "fuzz"
[model]
checkpoint = "unused.h5"
[scene]
container = { min = [0.0, 0.0, 0.0], max = [1.0, 1.0, 1.0] }
steps = 4
particle_radius = 0.025
[[scene.fluid]]
min = [0.42, 0.42, 0.3]
max = [0.58, 0.58, 0.45]
[design]
surface = { type = "funnel", R = 0.3, H = 0.2, r1 = 0.12, r2 = 0.05, transform = { translate = [0.5, 0.5, 0.3] } }
[[design.parameters]]
name = "r1"
lower = 0.06
upper = 0.28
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
ground = 0.3
band = 0.05
softness = 0.02
frames = [2, -1]
[optimizer]
backend = "nlopt"
algorithm = "LD_MMA"
)";
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const surfsup::design::Problem problem = surfsup::design::load_problem_text(kProblem, "fuzz.toml");
  const std::string spec(reinterpret_cast<const char*>(data), size);
  return surfsup::fuzz::refuse_or_read([&] { (void)surfsup::design::parse_grid_spec(spec, problem); });
}
