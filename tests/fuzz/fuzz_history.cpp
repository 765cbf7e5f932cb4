// Design histories (design/run.h): an HDF5 file. The seeds are valid files written by surfsup; the fuzzer mutates them.
#include "design/run.h"
#include "tests/fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto path = surfsup::fuzz::as_hdf5_file(data, size);
  return surfsup::fuzz::refuse_or_read([&] { (void)surfsup::design::read_history(path); });
}
