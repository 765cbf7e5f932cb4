// core/cluster.h in one process (no MPI launcher): rank 0 of 1, every item owned, collectives
// that return their input. The two-rank behaviour is tested through the CLI under mpirun
// (tests/apps/mpi_test.sh).
#include "core/cluster.h"

#include <gtest/gtest.h>

namespace surfsup::cluster {
namespace {

TEST(Cluster, OneProcessIsRankZeroOfOneAndOwnsEveryItem) {
  EXPECT_EQ(rank(), 0);
  EXPECT_EQ(size(), 1);
  EXPECT_TRUE(is_root());
  for (std::size_t k = 0; k < 5; ++k) EXPECT_TRUE(owns(k));
}

TEST(Cluster, OneProcessCollectivesReturnTheirInput) {
  barrier();
  std::vector<float> f{1.5f, -2.0f};
  broadcast(std::span<float>(f), 0);
  EXPECT_EQ(f, (std::vector<float>{1.5f, -2.0f}));
  EXPECT_EQ(allgather("abc"), std::vector<std::string>{"abc"});
  EXPECT_EQ(sum(-7), -7);
  EXPECT_TRUE(all_equal(42));
}

TEST(Cluster, FingerprintIsFnv1a64) {
  // Reference values of FNV-1a 64: the empty input is the offset basis; "a" is 0xaf63dc4c8601ec8c.
  EXPECT_EQ(fingerprint("", 0), 0xcbf29ce484222325ull);
  EXPECT_EQ(fingerprint("a", 1), 0xaf63dc4c8601ec8cull);
  const float x[2] = {1.0f, 2.0f}, y[2] = {1.0f, 2.0000002f};
  EXPECT_NE(fingerprint(x, sizeof x), fingerprint(y, sizeof y));  // one bit apart
}

}  // namespace
}  // namespace surfsup::cluster
