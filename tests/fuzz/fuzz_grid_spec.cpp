// `surfsup landscape --grid` specs (design/landscape.h) against the design tests' two-parameter problem.
#include <string>

#include "design/landscape.h"
#include "design/optimizers.h"
#include "tests/design/problem_text.h"
#include "tests/fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const surfsup::design::Problem problem =
      surfsup::design::load_problem_text(surfsup::design::test::base_problem(), "fuzz.toml");
  const std::string spec(reinterpret_cast<const char*>(data), size);
  return surfsup::fuzz::refuse_or_read([&] { (void)surfsup::design::parse_grid_spec(spec, problem); });
}
