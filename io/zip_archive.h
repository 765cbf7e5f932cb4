#pragma once
// Read-only access to the entries of a ZIP archive (libzip), e.g. Sweet Home 3D's furniture
// libraries (.sh3f: a catalogue of .properties files and OBJ models). Entries are read whole
// into memory; nothing is extracted to disk.
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

namespace surfsup::io {

class ZipArchive {
 public:
  // Opens the archive read-only (its central directory is checked). Throws Error naming the file
  // and libzip's reason (missing, not a ZIP archive, inconsistent).
  explicit ZipArchive(const std::filesystem::path& path);
  ~ZipArchive();
  ZipArchive(const ZipArchive&) = delete;
  ZipArchive& operator=(const ZipArchive&) = delete;
  ZipArchive(ZipArchive&&) noexcept;
  ZipArchive& operator=(ZipArchive&&) noexcept;

  const std::filesystem::path& path() const { return path_; }
  // Entry names in the archive's order (directories end in '/').
  const std::vector<std::string>& names() const { return names_; }
  bool contains(const std::string& name) const;
  // The uncompressed bytes of an entry. Throws Error naming the archive and the entry if there is
  // no such entry, it is larger than max_bytes, or it cannot be decompressed (CRC mismatch, an
  // unsupported method or encryption).
  std::string read(const std::string& name, std::uint64_t max_bytes = std::uint64_t{1} << 30) const;

 private:
  struct Handle;
  std::filesystem::path path_;
  std::unique_ptr<Handle> handle_;
  std::vector<std::string> names_;
};

}  // namespace surfsup::io
