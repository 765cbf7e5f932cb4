// Contact statistics: on a hand-made two-frame trajectory every figure is the one worked out by hand.
#include <gtest/gtest.h>

#include "core/error.h"
#include "sph/contact_stats.h"

namespace surfsup::sph {
namespace {

TEST(ContactStats, FiguresOfAHandMadeTrajectory) {
  Trajectory t;
  t.settings.frame_dt = 0.01;
  t.container_min = Eigen::Vector3d(-0.5, -0.5, 0.0);
  t.container_max = Eigen::Vector3d(0.5, 0.5, 2.0);
  t.surface_toml = "[surface]\ntype = \"sphere\"\nradius = 0.25\ntransform = { translate = [0.0, 0.0, 0.4] }\n";
  // Two particles; between the frames particle 0 moves 1 cm up (1 m/s), particle 1 stays.
  const float f0[] = {0.0f, 0.0f, 0.7f, 0.45f, 0.0f, 1.2f};
  const float f1[] = {0.0f, 0.0f, 0.71f, 0.45f, 0.0f, 1.2f};
  t.positions.dims = {2, 2, 3};
  t.positions.data.assign(f0, f0 + 6);
  t.positions.data.insert(t.positions.data.end(), f1, f1 + 6);
  t.times = {0.0, 0.01};
  const auto s = contact_series(t, 1.0);
  ASSERT_EQ(s.size(), 2u);
  EXPECT_NEAR(s[0].floor_min, 0.7, 1e-6);
  EXPECT_NEAR(s[0].floor_p01, 0.7, 1e-6);  // the lower of two
  EXPECT_NEAR(s[1].wall_min, 0.05, 1e-6);  // particle 1 is 5 cm from the +x wall
  EXPECT_NEAR(s[1].max_x, 0.45, 1e-6);
  EXPECT_NEAR(s[0].surface_min, 0.7 - 0.4 - 0.25, 1e-6);
  EXPECT_NEAR(s[1].surface_min, 0.71 - 0.4 - 0.25, 1e-6);
  EXPECT_NEAR(s[1].com_z, 0.5 * (0.71 + 1.2), 1e-6);
  EXPECT_DOUBLE_EQ(s[1].above, 0.5);
  EXPECT_NEAR(s[0].kinetic, 0.5 * 0.5 * 1.0, 1e-3);  // mean of 1/2 v^2 over the two particles
  EXPECT_NEAR(min_after(s, 0.005, &ContactFrame::floor_min), 0.71, 1e-6);
  EXPECT_NEAR(max_after(s, 0.0, &ContactFrame::com_z), 0.955, 1e-6);
  EXPECT_EQ(&at_time(s, 0.008), &s[1]);
}

TEST(ContactStats, RefusesAnEmptyTrajectory) {
  Trajectory t;
  EXPECT_THROW(contact_series(t, 1.0), Error);
}

}  // namespace
}  // namespace surfsup::sph
