#pragma once
// AtomicPath: write an output file under a temporary name beside the target and rename it into
// place on commit(), so an interrupted run never leaves a half-written result (DESIGN.md).
// If commit() is never called (exception, early return), the destructor removes the temporary.
#include <filesystem>
#include <string>

namespace surfsup {

class AtomicPath {
 public:
  // Creates the parent folder of `target` if needed. Throws Error if that fails.
  explicit AtomicPath(std::filesystem::path target);
  ~AtomicPath();
  AtomicPath(const AtomicPath&) = delete;
  AtomicPath& operator=(const AtomicPath&) = delete;

  // Where to write now: "<dir>/.<name>.tmp-<pid>-<n>".
  const std::filesystem::path& temp() const { return temp_; }
  const std::filesystem::path& target() const { return target_; }
  // Renames temp() onto target(). Throws Error if temp() does not exist or the rename fails.
  void commit();

 private:
  std::filesystem::path target_;
  std::filesystem::path temp_;
  bool committed_ = false;
};

// Writes `bytes` to `target` atomically.
void write_file_atomic(const std::filesystem::path& target, const std::string& bytes);
// Reads a whole file; throws Error naming the file if it cannot be read.
std::string read_file(const std::filesystem::path& path);

}  // namespace surfsup
