#pragma once
// Writes small ZIP archives for tests (libzip), entries stored or deflated.
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include <zip.h>

#include "core/error.h"

namespace surfsup::io::test {

struct ZipEntry {
  std::string name, bytes;
  bool deflate = true;
};

inline void write_zip(const std::filesystem::path& path, const std::vector<ZipEntry>& entries) {
  std::filesystem::remove(path);
  int code = 0;
  zip_t* z = zip_open(path.c_str(), ZIP_CREATE | ZIP_EXCL, &code);
  if (!z) fail("write_zip: cannot create {} (libzip error {})", path.string(), code);
  for (const ZipEntry& e : entries) {
    zip_source_t* src = zip_source_buffer(z, e.bytes.data(), e.bytes.size(), 0);
    const zip_int64_t index = src ? zip_file_add(z, e.name.c_str(), src, ZIP_FL_ENC_UTF_8) : -1;
    if (index < 0) {
      if (src) zip_source_free(src);
      zip_discard(z);
      fail("write_zip: cannot add {}", e.name);
    }
    zip_set_file_compression(z, static_cast<zip_uint64_t>(index), e.deflate ? ZIP_CM_DEFLATE : ZIP_CM_STORE, 0);
  }
  // The buffers must live until zip_close, which writes the archive.
  if (zip_close(z) != 0) {
    zip_discard(z);
    fail("write_zip: cannot write {}", path.string());
  }
}

}  // namespace surfsup::io::test
