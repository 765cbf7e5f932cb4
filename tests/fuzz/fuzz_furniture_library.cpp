// Sweet Home 3D furniture libraries (io/zip_archive.h, io/properties.h, io/furniture_catalog.h;
// `surfsup sdf-samples` reads them): the archive opened, its catalogue parsed, every listed OBJ
// model read and placed, the licence read.
// Two kinds of input: bytes that start as a ZIP archive ("PK") go to the reader as they are
// (libzip's checks, CRCs included, refuse nearly every mutation of them); any other bytes are the
// catalogue text, then after a NUL byte the text of an OBJ model, packed into an archive as
// PluginFurnitureCatalog.properties and m.obj, so that the mutations reach the catalogue and OBJ
// parsers themselves.
#include <string>

#include "io/furniture_catalog.h"
#include "io/zip_archive.h"
#include "tests/fuzz/fuzz_input.h"
#include "tests/io/zip_fixture.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::filesystem::path path;
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  if (bytes.rfind("PK", 0) == 0) {
    path = surfsup::fuzz::as_file(data, size, ".sh3f");
  } else {
    const auto nul = bytes.find('\0');
    path = surfsup::fuzz::as_file(nullptr, 0, ".sh3f");
    surfsup::io::test::write_zip(path, {{"PluginFurnitureCatalog.properties", bytes.substr(0, nul), false},
                                        {"m.obj", nul == std::string::npos ? std::string() : bytes.substr(nul + 1), false}});
  }
  return surfsup::fuzz::refuse_or_read([&] {
    const surfsup::io::ZipArchive zip(path);
    (void)surfsup::io::furniture_library_licence(zip);
    for (const auto& piece : surfsup::io::read_furniture_catalog(zip)) (void)surfsup::io::furniture_mesh(zip, piece);
  });
}
