// DeepSDF shape families (sdf/deep_sdf.h; what a problem's `type = "deepsdf"` surface names): an
// HDF5 file. The seed is a tiny family written by train-sdf, with its fit state; the fuzzer mutates it.
#include "sdf/deep_sdf.h"
#include "tests/fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto path = surfsup::fuzz::as_hdf5_file(data, size);
  return surfsup::fuzz::refuse_or_read([&] { (void)surfsup::sdf::DeepSdfFamily::load(path); });
}
