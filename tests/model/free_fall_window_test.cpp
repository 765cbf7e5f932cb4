// The free-fall window: where it ends (a wall, the floor, a surface within R), the centre of
// mass's acceleration by least squares (exact parabolas give their acceleration), Chamfer over it.
#include <cmath>
#include <vector>

#include <gtest/gtest.h>

#include "core/error.h"
#include "model/free_fall_window.h"
#include "sdf/primitives.h"
#include "sdf/transform.h"

namespace surfsup::model {
namespace {

const Eigen::Vector3d kLo(0, 0, 0), kHi(1, 1, 2);
const Eigen::Vector3d kG(0, 0, -9.81 * 0.005 * 0.005);  // m per frame^2

// A 3 x 3 x 3 lattice (spacing 0.05) with its lowest layer at z0, falling at `g_fraction` g from
// rest, frames 0..count-1, moved by `dx` per frame along x.
std::vector<Positions> falling_block(double z0, double g_fraction, int count, double dx = 0.0) {
  std::vector<Positions> out;
  for (int t = 0; t < count; ++t) {
    Positions p(27, 3);
    for (int i = 0; i < 27; ++i)
      p.row(i) << 0.45 + 0.05 * (i % 3) + dx * t, 0.45 + 0.05 * ((i / 3) % 3), z0 + 0.05 * (i / 9) + 0.5 * g_fraction * kG.z() * t * t;
    out.push_back(p);
  }
  return out;
}

TEST(FreeFallWindow, EndsBeforeTheFirstFrameWithinRadiusOfTheFloor) {
  const std::vector<Positions> truth = falling_block(1.0, 1.0, 200);
  // The lowest layer reaches z <= 0.09 when 0.91 = g dt^2 t^2 / 2 (g dt^2 = 2.4525e-4 m), t = 86.1:
  // frame 86 is the last with every particle farther than R.
  EXPECT_EQ(free_fall_window_end(truth, nullptr, kLo, kHi, 0.09), 86);
  // A sphere of radius 0.1 at z = 0.5 below the block: F <= R once the lowest layer is below
  // 0.5 + 0.1 + 0.09 = 0.69 (the column on the axis first), t = sqrt(2 * 0.31 / (g dt^2)) = 50.3.
  const sdf::SdfPtr ball = std::make_shared<sdf::Transform>(std::make_shared<sdf::Sphere>(0.1), Eigen::Vector3d(0.5, 0.5, 0.5),
                                                           Eigen::Vector3d::UnitZ(), 0.0, 1.0);
  EXPECT_EQ(free_fall_window_end(truth, ball.get(), kLo, kHi, 0.09), 50);
  // Thrown at a side wall: x of the last column reaches 1 - 0.09 after (0.91 - 0.55) / 0.01 = 36 frames.
  EXPECT_EQ(free_fall_window_end(falling_block(1.0, 1.0, 200, 0.01), nullptr, kLo, kHi, 0.09), 35);
  // Touching at frame 1 already: window 0..0.
  EXPECT_EQ(free_fall_window_end(falling_block(0.05, 1.0, 10), nullptr, kLo, kHi, 0.09), 0);
  EXPECT_THROW(free_fall_window_end({}, nullptr, kLo, kHi, 0.09), Error);
}

TEST(FreeFallWindow, StatsGiveTheCentreOfMassAccelerationAndChamfer) {
  const std::vector<Positions> truth = falling_block(1.0, 1.0, 60), slow = falling_block(1.0, 0.8, 60);
  const FreeFallStats same = free_fall_stats(truth, truth, 50, kG);
  EXPECT_NEAR(same.truth_accel, 1.0, 1e-9);
  EXPECT_NEAR(same.predicted_accel, 1.0, 1e-9);
  EXPECT_EQ(same.mean_chamfer, 0.0);
  const FreeFallStats s = free_fall_stats(slow, truth, 50, kG);
  EXPECT_NEAR(s.predicted_accel, 0.8, 1e-9);
  // Frame t lags by e_t = 0.2 |g dt^2| t^2 / 2 in z. While e_t is below half the lattice spacing
  // (t <= 22) each particle's nearest neighbour is its own true position: Chamfer 2 e_t.
  const FreeFallStats early = free_fall_stats(slow, truth, 20, kG);
  double expected = 0;
  for (int t = 1; t <= 20; ++t) expected += 2 * 0.2 * std::abs(kG.z()) * t * t / 2;
  EXPECT_NEAR(early.mean_chamfer, expected / 20, 1e-12);
  EXPECT_GT(s.mean_chamfer, early.mean_chamfer);
  EXPECT_THROW(free_fall_stats(truth, truth, 1, kG), Error);
  EXPECT_THROW(free_fall_stats(truth, truth, 60, kG), Error);
}

}  // namespace
}  // namespace surfsup::model
