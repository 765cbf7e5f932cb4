// Triangle mesh readers (io/mesh_io.h): the first byte picks the format (OBJ, STL, PLY, OFF),
// the rest is the file.
#include "io/mesh_io.h"
#include "tests/fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  static const char* kExt[] = {".obj", ".stl", ".ply", ".off"};
  const auto path = surfsup::fuzz::as_file(data + 1, size - 1, kExt[data[0] % 4]);
  return surfsup::fuzz::refuse_or_read([&] { (void)surfsup::io::read_mesh(path); });
}
