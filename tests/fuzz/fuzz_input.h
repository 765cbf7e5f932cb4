#pragma once
// Shared by the libFuzzer targets of tests/fuzz (issue "Reliability pass"). Each target feeds the
// fuzzer's bytes to one reader of outside input. The contract under test: bad input is refused
// with surfsup::Error (a message naming the file and what is wrong), never a crash, a sanitizer
// report, another exception type, or an allocation above the cap scripts/fuzz sets.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "core/error.h"
#include "io/hdf5_integrity.h"

namespace surfsup::fuzz {

// The bytes as a file with this extension (readers take paths): one per process, overwritten by
// every input.
inline std::filesystem::path as_file(const std::uint8_t* data, std::size_t size, const std::string& extension) {
  const std::filesystem::path p =
      std::filesystem::temp_directory_path() / ("surfsup_fuzz_" + std::to_string(::getpid()) + extension);
  std::ofstream(p, std::ios::binary | std::ios::trunc).write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  return p;
}

// An HDF5 input. By default the bytes go to the reader as they are, as a damaged file would: a
// mutation anywhere after surfsup's integrity header (io/hdf5_integrity.h) is refused by its CRC
// before libhdf5 parses the file. With SURFSUP_FUZZ_RESEAL=1 the header is rewritten to match the
// mutated bytes, so they reach libhdf5 and surfsup's own readers: a file that is wrong but carries
// a valid header, which only a writer of such files makes. That mode fuzzes libhdf5 1.10.8 itself
// as much as surfsup (results/reliability.md).
inline std::filesystem::path as_hdf5_file(const std::uint8_t* data, std::size_t size) {
  const std::filesystem::path p = as_file(data, size, ".h5");
  static const bool reseal = [] {
    const char* v = std::getenv("SURFSUP_FUZZ_RESEAL");
    return v && std::string(v) == "1";
  }();
  if (reseal && size >= io::kUserBlockBytes) io::seal_integrity(p);
  return p;
}

// Runs the reader; surfsup::Error is the expected refusal. Anything else escapes, and libFuzzer
// reports it as a crash with the input that caused it.
template <class F>
int refuse_or_read(F&& reader) {
  try {
    reader();
  } catch (const Error&) {
  }
  return 0;
}

}  // namespace surfsup::fuzz
