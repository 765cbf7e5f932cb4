// Design problem text (design/problem.h, through design::load_problem_text).
#include <string>

#include "design/optimizers.h"
#include "tests/fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  return surfsup::fuzz::refuse_or_read([&] { (void)surfsup::design::load_problem_text(text, "fuzz.toml"); });
}
