// SPH scene files (sph/scene.h), with the initial state they describe.
#include "sph/scene.h"
#include "tests/fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto path = surfsup::fuzz::as_file(data, size, ".toml");
  return surfsup::fuzz::refuse_or_read([&] { (void)surfsup::sph::load_scene(path); });
}
