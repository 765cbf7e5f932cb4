// core/resources.h: the machine's memory (overridable), and the refusal with the estimate.
#include "core/resources.h"

#include <cstdlib>
#include <limits>

#include <gtest/gtest.h>

#include "core/error.h"

namespace surfsup {
namespace {

TEST(Resources, PhysicalMemoryIsPositiveAndOverridable) {
  ::unsetenv("SURFSUP_MEMORY_BYTES");
  EXPECT_GT(physical_memory_bytes(), 1e8);  // more than 100 MB on any machine that builds this
  ::setenv("SURFSUP_MEMORY_BYTES", "123456789", 1);
  EXPECT_EQ(physical_memory_bytes(), 123456789.0);
  ::setenv("SURFSUP_MEMORY_BYTES", "not a number", 1);
  EXPECT_GT(physical_memory_bytes(), 1e8);  // ignored
  ::unsetenv("SURFSUP_MEMORY_BYTES");
}

TEST(Resources, ARefusalNamesTheJobTheEstimateAndTheMachine) {
  ::setenv("SURFSUP_MEMORY_BYTES", "1073741824", 1);  // 1 GiB
  EXPECT_NO_THROW(check_fits_in_memory(1073741824.0, "x", "y"));
  try {
    check_fits_in_memory(3.0 * 1073741824.0, "scene.toml: the simulation", "1e6 particles");
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "scene.toml: the simulation needs about 3 GiB of memory (1e6 particles); this machine has 1.0 GiB");
  }
  EXPECT_THROW(check_fits_in_memory(std::numeric_limits<double>::infinity(), "x", "y"), Error);
  EXPECT_THROW(check_fits_in_memory(std::numeric_limits<double>::quiet_NaN(), "x", "y"), Error);
  ::unsetenv("SURFSUP_MEMORY_BYTES");
}

}  // namespace
}  // namespace surfsup
