// Surface TOML files (sdf/surface_toml.h): parse, then evaluate F and grad F at a point, since a
// surface that parses must also evaluate.
#include <Eigen/Core>

#include "sdf/surface_toml.h"
#include "tests/fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto path = surfsup::fuzz::as_file(data, size, ".toml");
  return surfsup::fuzz::refuse_or_read([&] {
    const surfsup::sdf::SdfPtr s = surfsup::sdf::load_surface_file(path);
    surfsup::sdf::Points p(2, 3);
    p << 0.1, 0.2, 0.3, -0.5, 0.0, 0.7;
    Eigen::VectorXd F;
    surfsup::sdf::Points grad;
    s->values_and_gradients(p, F, grad);
  });
}
