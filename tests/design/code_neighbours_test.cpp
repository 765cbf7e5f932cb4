// design/code_neighbours.h on the tiny two-shape family: a training code's nearest shape is itself
// at distance 0, then the other at their distance; the spread of two codes is that distance.
#include "design/code_neighbours.h"

#include <gtest/gtest.h>

#include "core/error.h"
#include "tests/sdf/tiny_deep_sdf_family.h"

namespace surfsup::design {
namespace {

TEST(CodeNeighbours, NearestTrainingShapesAndTheFamilysSpread) {
  const sdf::DeepSdfFamily fam = sdf::DeepSdfFamily::load(sdf::test::tiny_deep_sdf_family("surfsup_code_neighbours_test"));
  const Eigen::VectorXd box = fam.code_of("box"), sphere = fam.code_of("sphere");
  const double apart = (box - sphere).norm();
  ASSERT_GT(apart, 0.0);
  const CodeNeighbours nb = code_neighbours(fam, box, 5);  // k clamped to the 2 shapes
  ASSERT_EQ(nb.nearest.size(), 2u);
  EXPECT_EQ(nb.nearest[0].first, "box");
  EXPECT_EQ(nb.nearest[0].second, 0.0);
  EXPECT_EQ(nb.nearest[1].first, "sphere");
  EXPECT_DOUBLE_EQ(nb.nearest[1].second, apart);
  EXPECT_DOUBLE_EQ(nb.norm, box.norm());
  const FamilySpread s = family_spread(fam);
  EXPECT_EQ(s.shapes, 2);
  EXPECT_DOUBLE_EQ(s.nearest_median, apart);
  EXPECT_DOUBLE_EQ(s.nearest_max, apart);
  EXPECT_NEAR(s.rms_radius, apart / 2, 1e-15);
  EXPECT_EQ(s.code_sigma, fam.code_sigma);
  sdf::DeepSdfFamily one = fam;
  one.codes = fam.codes.topRows(1);
  EXPECT_THROW(family_spread(one), Error);
}

}  // namespace
}  // namespace surfsup::design
