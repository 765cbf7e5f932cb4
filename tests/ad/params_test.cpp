#include "ad/params.h"

#include <cmath>

#include <gtest/gtest.h>

#include "core/error.h"

namespace surfsup::ad {
namespace {

TEST(ParamBuffer, SlicesArePackedInOrderOfAddition) {
  ParamBuffer<float> p;
  EXPECT_EQ(p.add("enc/w", 2, 3), 0);
  EXPECT_EQ(p.add("enc/b", 1, 3), 1);
  EXPECT_EQ(p.add("dec/w", 3, 4), 2);
  ASSERT_EQ(p.num_slices(), 3);
  EXPECT_EQ(p.size(), 6 + 3 + 12);
  EXPECT_EQ(p.slice(0), (ParamSlice{"enc/w", 2, 3, 0}));
  EXPECT_EQ(p.slice(1), (ParamSlice{"enc/b", 1, 3, 6}));
  EXPECT_EQ(p.slice(2), (ParamSlice{"dec/w", 3, 4, 9}));
  EXPECT_EQ(p.slices().size(), 3u);
  EXPECT_EQ(p.values().cwiseAbs().maxCoeff(), 0.0f);  // new slices are zero
}

TEST(ParamBuffer, LooksUpSlicesByName) {
  ParamBuffer<double> p;
  p.add("a", 1, 1);
  p.add("b", 2, 2);
  EXPECT_EQ(p.find("b"), 1);
  EXPECT_EQ(p.find("c"), std::nullopt);
  EXPECT_EQ(p.index_of("a"), 0);
  EXPECT_THROW(p.index_of("c"), Error);
  EXPECT_THROW(p.slice(2), Error);
  EXPECT_EQ(p.view("b").rows(), 2);
}

TEST(ParamBuffer, RejectsDuplicateAndEmptyNamesAndNegativeShapes) {
  ParamBuffer<double> p;
  p.add("w", 2, 2);
  EXPECT_THROW(p.add("w", 1, 1), Error);
  EXPECT_THROW(p.add("", 1, 1), Error);
  EXPECT_THROW(p.add("v", -1, 1), Error);
  EXPECT_EQ(p.num_slices(), 1);
}

TEST(ParamBuffer, ViewIsTheRowMajorSliceOfTheFlatVector) {
  ParamBuffer<double> p;
  p.add("first", 1, 2);
  const Index w = p.add("w", 2, 3);
  p.view(w)(1, 2) = 5.0;
  p.view(w)(0, 1) = 7.0;
  EXPECT_EQ(p.values()[2 + 1 * 3 + 2], 5.0);
  EXPECT_EQ(p.values()[2 + 0 * 3 + 1], 7.0);
  const ParamBuffer<double>& cp = p;
  EXPECT_EQ(cp.view("w")(1, 2), 5.0);
}

TEST(ParamBuffer, ZerosLikeAndCastKeepTheLayout) {
  ParamBuffer<double> p;
  p.add("w", 2, 3);
  p.add("b", 1, 3);
  for (Index k = 0; k < p.size(); ++k) p.values()[k] = 0.25 * static_cast<double>(k + 1);
  const ParamBuffer<double> g = p.zeros_like();
  EXPECT_TRUE(g.same_layout(p));
  EXPECT_EQ(g.values().cwiseAbs().maxCoeff(), 0.0);
  const ParamBuffer<float> f = p.cast<float>();
  EXPECT_EQ(f.slices(), p.slices());
  EXPECT_EQ(f.values().cast<double>(), p.values());  // quarters are exact in float
  ParamBuffer<double> other;
  other.add("w", 3, 2);
  other.add("b", 1, 3);
  EXPECT_FALSE(other.same_layout(p));
}

TEST(ParamBuffer, InitialisersAreSeededAndWithinTheirLimits) {
  ParamBuffer<float> p;
  const Index w = p.add("w", 40, 24);
  const Index b = p.add("b", 1, 24);
  std::mt19937_64 rng1(42), rng2(42);
  p.glorot_uniform(w, rng1);
  ParamBuffer<float> q = p.zeros_like();
  q.glorot_uniform(w, rng2);
  EXPECT_EQ(p.view(w), q.view(w));

  const float glorot = std::sqrt(6.0f / 64.0f);
  EXPECT_LE(p.view(w).cwiseAbs().maxCoeff(), glorot);
  EXPECT_GT(p.view(w).cwiseAbs().maxCoeff(), 0.9f * glorot);  // 960 draws fill the range
  EXPECT_NEAR(p.view(w).mean(), 0.0f, 0.05f * glorot);

  p.he_uniform(w, rng1);
  const float he = std::sqrt(6.0f / 40.0f);
  EXPECT_LE(p.view(w).cwiseAbs().maxCoeff(), he);
  EXPECT_GT(p.view(w).cwiseAbs().maxCoeff(), glorot);

  p.fill(b, 1.5f);
  EXPECT_EQ(p.view(b), Mat<float>::Constant(1, 24, 1.5f));
}

}  // namespace
}  // namespace surfsup::ad
