// Training recipes (apps/training_recipe.h, `surfsup train`): parsed and checked; no data is read.
#include "apps/training_recipe.h"
#include "tests/fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto path = surfsup::fuzz::as_file(data, size, ".toml");
  return surfsup::fuzz::refuse_or_read([&] { (void)surfsup::apps::parse_recipe(path); });
}
