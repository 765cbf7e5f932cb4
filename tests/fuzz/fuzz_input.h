#pragma once
// Shared by the libFuzzer targets of tests/fuzz (issue "Reliability pass"). Each target feeds the
// fuzzer's bytes to one reader of outside input. The contract under test: bad input is refused
// with surfsup::Error (a message naming the file and what is wrong), never a crash, a sanitizer
// report, another exception type, or an allocation above the cap scripts/fuzz sets.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>

#include "core/error.h"

namespace surfsup::fuzz {

// The bytes as a file with this extension (readers take paths): one per process, overwritten by
// every input.
inline std::filesystem::path as_file(const std::uint8_t* data, std::size_t size, const std::string& extension) {
  const std::filesystem::path p =
      std::filesystem::temp_directory_path() / ("surfsup_fuzz_" + std::to_string(::getpid()) + extension);
  std::ofstream(p, std::ios::binary | std::ios::trunc).write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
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
