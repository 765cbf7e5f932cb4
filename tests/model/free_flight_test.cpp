// Free-flight check on hand-made trajectories (model/free_flight.h).
#include <cmath>

#include <gtest/gtest.h>

#include "core/error.h"
#include "model/free_flight.h"
#include "sdf/primitives.h"

namespace surfsup::model {
namespace {

const Eigen::Vector3d kLo(0, 0, 0), kHi(1, 1, 2);
const Eigen::Vector3d kG(0, 0, -2.45e-4);  // 9.81 m/s^2 * (5 ms)^2
constexpr double kR = 0.09;

// Frame t of particles thrown from x0 with per-frame velocity v0 under acceleration a (per frame^2).
Positions thrown(const std::vector<Eigen::Vector3d>& x0, const std::vector<Eigen::Vector3d>& v0,
                 const Eigen::Vector3d& a, int t) {
  Positions p(static_cast<Eigen::Index>(x0.size()), 3);
  for (std::size_t i = 0; i < x0.size(); ++i)
    p.row(static_cast<Eigen::Index>(i)) = (x0[i] + t * v0[i] + 0.5 * t * t * a).transpose();
  return p;
}

FreeFlightStats run(const sdf::Sdf* surface, const std::vector<Eigen::Vector3d>& x0,
                    const std::vector<Eigen::Vector3d>& v0, const Eigen::Vector3d& a, int frames) {
  FreeFlightAccumulator acc(surface, kLo, kHi, kR, kG);
  for (int t = 0; t < frames; ++t) acc.add_frame(thrown(x0, v0, a, t));
  return acc.result();
}

TEST(FreeFlight, ExactFreeFallGivesOneAndNoError) {
  // Two particles far apart and far from the walls: every interior frame is a sample.
  const auto s = run(nullptr, {{0.3, 0.3, 1.0}, {0.7, 0.7, 1.2}}, {{0.002, 0, 0.01}, {0, -0.001, 0.005}}, kG, 10);
  EXPECT_EQ(s.samples, 2 * 8);
  EXPECT_NEAR(s.along_g, 1.0, 1e-9);
  EXPECT_NEAR(s.rms_error, 0.0, 1e-9);
}

TEST(FreeFlight, HalfGravityAndSidewaysDriftAreMeasured) {
  const auto half = run(nullptr, {{0.5, 0.5, 1.0}}, {{0, 0, 0}}, 0.5 * kG, 6);
  EXPECT_EQ(half.samples, 4);
  EXPECT_NEAR(half.along_g, 0.5, 1e-9);
  EXPECT_NEAR(half.rms_error, 0.5, 1e-9);
  // g plus a sideways |g| / 4: along g 1, error 0.25.
  const Eigen::Vector3d side = kG + Eigen::Vector3d(0.25 * kG.norm(), 0, 0);
  const auto drift = run(nullptr, {{0.5, 0.5, 1.0}}, {{0, 0, 0}}, side, 6);
  EXPECT_NEAR(drift.along_g, 1.0, 1e-9);
  EXPECT_NEAR(drift.rms_error, 0.25, 1e-9);
}

TEST(FreeFlight, ParticlesTouchingAnotherTheSurfaceOrAWallAreNotSamples) {
  // A pair 5 cm apart (within R), one 5 cm under the lid, one 5 cm above a unit sphere at the
  // origin of a container around it; none is free, whatever its motion.
  const std::vector<Eigen::Vector3d> v0(4, Eigen::Vector3d::Zero());
  const sdf::Sphere sphere(0.2);
  FreeFlightAccumulator acc(&sphere, Eigen::Vector3d(-1, -1, -1), Eigen::Vector3d(1, 1, 1), kR, kG);
  const std::vector<Eigen::Vector3d> x0{{0.5, 0.5, 0}, {0.55, 0.5, 0}, {-0.5, -0.5, 0.95}, {0, 0, 0.25}};
  for (int t = 0; t < 6; ++t) acc.add_frame(thrown(x0, v0, 0.3 * kG, t));
  EXPECT_EQ(acc.result().samples, 0);
  EXPECT_EQ(acc.result().along_g, 0.0);
  // The same particles spread out and away from the sphere and the walls are all samples.
  FreeFlightAccumulator far(&sphere, Eigen::Vector3d(-1, -1, -1), Eigen::Vector3d(1, 1, 1), kR, kG);
  const std::vector<Eigen::Vector3d> y0{{0.5, 0.5, 0}, {0.5, -0.5, 0}, {-0.5, -0.5, 0.5}, {0, 0, 0.5}};
  for (int t = 0; t < 6; ++t) far.add_frame(thrown(y0, v0, 0.3 * kG, t));
  EXPECT_EQ(far.result().samples, 4 * 4);
  EXPECT_NEAR(far.result().along_g, 0.3, 1e-9);
}

TEST(FreeFlight, PoolingWeighsBySampleCount) {
  const FreeFlightStats a{2, 1.0, 0.0}, b{6, 0.5, 0.5};
  const FreeFlightStats p = pool(a, b);
  EXPECT_EQ(p.samples, 8);
  EXPECT_DOUBLE_EQ(p.along_g, (2 * 1.0 + 6 * 0.5) / 8);
  EXPECT_DOUBLE_EQ(p.rms_error, std::sqrt(6 * 0.25 / 8));
  const FreeFlightStats none = pool(FreeFlightStats{}, FreeFlightStats{});
  EXPECT_EQ(none.samples, 0);
  EXPECT_EQ(none.along_g, 0.0);
  EXPECT_EQ(pool(FreeFlightStats{}, b).along_g, b.along_g);
}

TEST(FreeFlight, BadArgumentsAndChangingParticleCountsAreErrors) {
  EXPECT_THROW(FreeFlightAccumulator(nullptr, kLo, kHi, 0.0, kG), Error);
  EXPECT_THROW(FreeFlightAccumulator(nullptr, kHi, kLo, kR, kG), Error);
  EXPECT_THROW(FreeFlightAccumulator(nullptr, kLo, kHi, kR, Eigen::Vector3d::Zero()), Error);
  FreeFlightAccumulator acc(nullptr, kLo, kHi, kR, kG);
  acc.add_frame(Positions::Constant(2, 3, 0.5));
  EXPECT_THROW(acc.add_frame(Positions::Constant(3, 3, 0.5)), Error);
}

}  // namespace
}  // namespace surfsup::model
