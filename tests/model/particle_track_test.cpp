// particle_track (model/particle_track.h).
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "core/error.h"
#include "model/particle_track.h"

namespace surfsup::model {
namespace {

// Particle 0 under constant acceleration a from p0 with velocity v0 (positions at t dt);
// particle 1 a fixed distance d from it along x; particle 2 far away.
std::vector<Positions> frames(int count, double dt, double d) {
  const Eigen::RowVector3d p0(0.1, 0.2, 0.3), v0(1.0, -2.0, 0.5), a(0.0, 3.0, -9.81);
  std::vector<Positions> f;
  for (int t = 0; t < count; ++t) {
    const double s = t * dt;
    Positions x(3, 3);
    x.row(0) = p0 + s * v0 + 0.5 * s * s * a;
    x.row(1) = x.row(0) + Eigen::RowVector3d(d, 0, 0);
    x.row(2) = Eigen::RowVector3d(5, 5, 5);
    f.push_back(x);
  }
  return f;
}

TEST(ParticleTrack, DifferencesGiveVelocityAndAccelerationInSiUnits) {
  const double dt = 0.005;
  const auto f = frames(10, dt, 0.05);
  const auto track = particle_track(f, 0, 4, dt, 0.09);
  ASSERT_EQ(track.size(), 4u);
  for (std::size_t k = 0; k < track.size(); ++k) {
    const TrackPoint& p = track[k];
    EXPECT_EQ(p.frame, 6 + static_cast<int>(k));
    EXPECT_EQ(p.position, f[static_cast<std::size_t>(p.frame)].row(0).transpose());
    // Backward difference of a parabola: v(t) - a dt / 2; the second difference is exact.
    const double t = p.frame * dt;
    const Eigen::Vector3d v = Eigen::Vector3d(1.0, -2.0, 0.5) + (t - 0.5 * dt) * Eigen::Vector3d(0.0, 3.0, -9.81);
    EXPECT_LT((p.velocity - v).norm(), 1e-9);
    EXPECT_LT((p.acceleration - Eigen::Vector3d(0.0, 3.0, -9.81)).norm(), 1e-6);
    EXPECT_EQ(p.neighbours, 1);  // particle 1 at 5 cm; particle 2 far away
  }
  EXPECT_EQ(particle_track(f, 0, 4, dt, 0.04)[0].neighbours, 0);  // R below the 5 cm
}

TEST(ParticleTrack, ShortRolloutsGiveNaNWhereADifferenceIsMissing) {
  const auto f = frames(2, 0.01, 0.05);
  const auto track = particle_track(f, 1, 8, 0.01, 0.09);
  ASSERT_EQ(track.size(), 2u);
  EXPECT_EQ(track[0].frame, 0);
  EXPECT_TRUE(track[0].velocity.array().isNaN().all());
  EXPECT_TRUE(track[1].velocity.allFinite());
  EXPECT_TRUE(track[1].acceleration.array().isNaN().all());
}

TEST(ParticleTrack, BadInputThrows) {
  const auto f = frames(5, 0.01, 0.05);
  EXPECT_THROW(particle_track({}, 0, 3, 0.01, 0.09), Error);
  EXPECT_THROW(particle_track(f, 3, 3, 0.01, 0.09), Error);
  EXPECT_THROW(particle_track(f, -1, 3, 0.01, 0.09), Error);
  EXPECT_THROW(particle_track(f, 0, 0, 0.01, 0.09), Error);
  EXPECT_THROW(particle_track(f, 0, 3, 0.0, 0.09), Error);
  EXPECT_THROW(particle_track(f, 0, 3, 0.01, -1.0), Error);
}

}  // namespace
}  // namespace surfsup::model
