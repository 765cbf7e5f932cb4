#include "io/zip_archive.h"

#include <algorithm>

#include <zip.h>

#include "core/error.h"

namespace surfsup::io {

struct ZipArchive::Handle {
  zip_t* zip = nullptr;
  ~Handle() {
    if (zip) zip_discard(zip);  // read-only: nothing to write back
  }
};

ZipArchive::ZipArchive(const std::filesystem::path& path) : path_(path), handle_(std::make_unique<Handle>()) {
  int code = 0;
  handle_->zip = zip_open(path.c_str(), ZIP_RDONLY | ZIP_CHECKCONS, &code);
  if (!handle_->zip) {
    zip_error_t error;
    zip_error_init_with_code(&error, code);
    const std::string why = zip_error_strerror(&error);
    zip_error_fini(&error);
    fail("{}: cannot open as a ZIP archive: {}", path.string(), why);
  }
  const zip_int64_t n = zip_get_num_entries(handle_->zip, 0);
  names_.reserve(static_cast<std::size_t>(std::max<zip_int64_t>(n, 0)));
  for (zip_int64_t i = 0; i < n; ++i) {
    const char* name = zip_get_name(handle_->zip, static_cast<zip_uint64_t>(i), ZIP_FL_ENC_GUESS);
    if (!name) fail("{}: entry {} has no readable name: {}", path.string(), i, zip_strerror(handle_->zip));
    names_.emplace_back(name);
  }
}

ZipArchive::~ZipArchive() = default;
ZipArchive::ZipArchive(ZipArchive&&) noexcept = default;
ZipArchive& ZipArchive::operator=(ZipArchive&&) noexcept = default;

bool ZipArchive::contains(const std::string& name) const {
  return std::find(names_.begin(), names_.end(), name) != names_.end();
}

std::string ZipArchive::read(const std::string& name, std::uint64_t max_bytes) const {
  zip_t* z = handle_->zip;
  const zip_int64_t index = zip_name_locate(z, name.c_str(), ZIP_FL_ENC_GUESS);
  if (index < 0) fail("{}: no entry '{}'", path_.string(), name);
  zip_stat_t st;
  zip_stat_init(&st);
  if (zip_stat_index(z, static_cast<zip_uint64_t>(index), 0, &st) != 0 || !(st.valid & ZIP_STAT_SIZE))
    fail("{}: entry '{}': no size: {}", path_.string(), name, zip_strerror(z));
  if (st.size > max_bytes)
    fail("{}: entry '{}' is {} bytes uncompressed, more than the {} allowed", path_.string(), name, st.size, max_bytes);
  zip_file_t* f = zip_fopen_index(z, static_cast<zip_uint64_t>(index), 0);
  if (!f) fail("{}: entry '{}': cannot open: {}", path_.string(), name, zip_strerror(z));
  std::string out(static_cast<std::size_t>(st.size), '\0');
  zip_uint64_t done = 0;
  while (done < st.size) {
    const zip_int64_t got = zip_fread(f, out.data() + done, st.size - done);
    if (got <= 0) {
      const std::string why = got < 0 ? zip_file_strerror(f) : "unexpected end of data";
      zip_fclose(f);
      fail("{}: entry '{}': cannot decompress: {}", path_.string(), name, why);
    }
    done += static_cast<zip_uint64_t>(got);
  }
  // libzip checks the entry's CRC-32 when a read reaches the end of the data: one more read,
  // which returns 0 bytes, or -1 on a mismatch.
  char extra = 0;
  if (const zip_int64_t got = zip_fread(f, &extra, 1); got != 0) {
    const std::string why = got < 0 ? zip_file_strerror(f) : "more data than its recorded size";
    zip_fclose(f);
    fail("{}: entry '{}': {}", path_.string(), name, why);
  }
  if (const int rc = zip_fclose(f); rc != 0) {
    zip_error_t error;
    zip_error_init_with_code(&error, rc);
    const std::string why = zip_error_strerror(&error);
    zip_error_fini(&error);
    fail("{}: entry '{}': {}", path_.string(), name, why);
  }
  return out;
}

}  // namespace surfsup::io
