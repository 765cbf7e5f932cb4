// Writes the tiny random model of tests/design/tiny_model.h as a checkpoint, for the tests that
// run programs (the C example, the find_package consumer): write_tiny_model <out.h5>.
#include <cstdio>
#include <exception>

#include "model/checkpoint.h"
#include "tests/design/tiny_model.h"

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: write_tiny_model <out.h5>\n");
    return 2;
  }
  try {
    surfsup::model::save_checkpoint(argv[1], surfsup::design::test::tiny_model<float>());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
  return 0;
}
