// Ranks and Spearman's correlation against hand-computed values.
#include <cmath>
#include <vector>

#include <gtest/gtest.h>

#include "core/error.h"
#include "core/statistics.h"

namespace surfsup {
namespace {

TEST(Statistics, TiesGetTheirMeanRank) {
  const std::vector<double> v{3.0, 1.0, 2.0, 2.0, 5.0};
  EXPECT_EQ(ranks(v), (std::vector<double>{4.0, 1.0, 2.5, 2.5, 5.0}));
}

TEST(Statistics, SpearmanOfMonotoneMapsIsPlusOrMinusOne) {
  const std::vector<double> a{0.1, 0.5, 0.2, 0.9, 0.3};
  std::vector<double> up, down;
  for (double x : a) {
    up.push_back(std::exp(3 * x));  // increasing, not linear
    down.push_back(-x * x * x);
  }
  EXPECT_DOUBLE_EQ(spearman(a, up), 1.0);
  EXPECT_DOUBLE_EQ(spearman(a, down), -1.0);
  EXPECT_DOUBLE_EQ(spearman(a, a), 1.0);
}

TEST(Statistics, SpearmanMatchesTheTextbookFormula) {
  // No ties: rho = 1 - 6 sum d^2 / (n (n^2 - 1)). Ranks a: 1 2 3 4 5, b: 2 1 4 3 5 -> sum d^2 = 4.
  const std::vector<double> a{1, 2, 3, 4, 5}, b{20, 10, 40, 30, 50};
  EXPECT_NEAR(spearman(a, b), 1.0 - 6.0 * 4 / (5 * 24), 1e-15);
}

TEST(Statistics, SpearmanIsUndefinedForConstantOrTooFewPoints) {
  EXPECT_TRUE(std::isnan(spearman(std::vector<double>{1, 2, 3}, std::vector<double>{4, 4, 4})));
  EXPECT_TRUE(std::isnan(spearman(std::vector<double>{1, 2}, std::vector<double>{1, 2})));
  EXPECT_TRUE(std::isnan(spearman(std::vector<double>{1, 2, 3}, std::vector<double>{1, 2})));
  EXPECT_THROW(ranks(std::vector<double>{1, NAN}), Error);
}

}  // namespace
}  // namespace surfsup
