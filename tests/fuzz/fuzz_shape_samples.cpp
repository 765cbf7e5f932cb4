// A shape family's samples (sdf/shape_samples.h; what train-sdf reads): an HDF5 file. The seed is a
// tiny chair's samples written by sdf-samples, with domain points; the fuzzer mutates it.
#include "sdf/shape_samples.h"
#include "tests/fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto path = surfsup::fuzz::as_hdf5_file(data, size);
  return surfsup::fuzz::refuse_or_read([&] { (void)surfsup::sdf::ShapeSamples::load(path); });
}
