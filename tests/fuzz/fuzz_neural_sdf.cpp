// Neural SDF weights (sdf/neural_sdf.h): an HDF5 file. The seeds are valid files written by surfsup; the fuzzer mutates them.
#include "sdf/neural_sdf.h"
#include "tests/fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto path = surfsup::fuzz::as_hdf5_file(data, size);
  return surfsup::fuzz::refuse_or_read([&] { (void)surfsup::sdf::NeuralSdf::load(path); });
}
