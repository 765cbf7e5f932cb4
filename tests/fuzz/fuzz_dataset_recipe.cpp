// Dataset recipes (sph/dataset.h): parse and draw the first training scene.
#include "sph/dataset.h"
#include "tests/fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto path = surfsup::fuzz::as_file(data, size, ".toml");
  return surfsup::fuzz::refuse_or_read([&] { (void)surfsup::sph::draw_scene(path, "train", 0); });
}
