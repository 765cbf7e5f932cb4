// Shape-family recipes (apps/sdf_family_recipe.h, `surfsup sdf-samples` and `train-sdf`): parsed
// and checked; no library is opened.
#include "apps/sdf_family_recipe.h"
#include "tests/fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto path = surfsup::fuzz::as_file(data, size, ".toml");
  return surfsup::fuzz::refuse_or_read([&] { (void)surfsup::apps::parse_sdf_family_recipe(path); });
}
