// model/free_fall_response.h: a model whose step is exactly the ballistic acceleration (zero
// weights, the decoder bias = g) falls at 1 g in one step, in its rollout and from the
// configuration alone (k = 0), whatever its history, and every particle does whatever its
// neighbours; windows too short are left out.
#include "model/free_fall_response.h"

#include <gtest/gtest.h>

#include "core/error.h"
#include "model/model.h"

namespace surfsup::model {
namespace {

ModelConfig config() {
  ModelConfig c;
  c.features.radius = 0.09;
  c.features.container_lo = Eigen::Vector3d::Zero();
  c.features.container_hi = Eigen::Vector3d::Ones();
  c.features.vel_std = Eigen::Vector3d::Constant(2e-3);
  c.acc_std = Eigen::Vector3d::Constant(1e-4);
  c.gnn = GnnConfig::small(FeatureBuilder(c.features).node_dim());
  c.gnn.latent = 8;
  c.gnn.message_passing = 1;
  return c;
}

// A 3 x 3 x 3 lattice falling freely from rest, far from the walls: `frames` frames.
std::vector<Positions> ballistic(int frames, double g_frame) {
  std::vector<Positions> out;
  for (int f = 0; f < frames; ++f) {
    Positions p(27, 3);
    for (int i = 0; i < 27; ++i)
      p.row(i) << 0.4 + 0.04 * (i % 3), 0.4 + 0.04 * ((i / 3) % 3), 0.6 + 0.04 * (i / 9) + 0.5 * g_frame * f * f;
    out.push_back(p);
  }
  return out;
}

TEST(FreeFallResponse, AModelThatReturnsGFallsAtOneGEverywhere) {
  const ModelConfig c = config();
  Model<float> m(c);
  const Eigen::Vector3d gravity(0, 0, -9.81);
  const double g_frame = gravity.z() * c.dt * c.dt;
  const Eigen::Vector3d a = m.normalize_acceleration(Eigen::Vector3d(0, 0, g_frame));
  const Eigen::Index bias = m.params().index_of("decoder/linear_" + std::to_string(c.gnn.mlp_hidden_layers) + "/b");
  for (int d = 0; d < 3; ++d) m.params().view(bias)(0, d) = static_cast<float>(a[d]);
  const auto frames = ballistic(40, g_frame);
  const FreeFallResponse r =
      free_fall_response(m, frames, nullptr, nullptr, c.features.container_lo, c.features.container_hi, gravity, 1e-4, 3);
  EXPECT_EQ(r.window, 40 - 1 - c.features.num_velocities);
  EXPECT_NEAR(r.truth, 1.0, 1e-6);
  // Float storage of the output is the only error.
  EXPECT_NEAR(r.one_step, 1.0, 1e-4);
  EXPECT_NEAR(r.noisy, 1.0, 1e-4);
  EXPECT_NEAR(r.configuration, 1.0, 1e-4);
  EXPECT_NEAR(r.history(), 0.0, 1e-4);
  EXPECT_NEAR(r.fixed_point(), 1.0, 1e-3);
  EXPECT_NEAR(r.rollout, 1.0, 1e-3);
  // Per particle by neighbours within R = 0.09 of the 0.04-spaced 3 x 3 x 3 lattice: a corner
  // has the 16 lattice offsets (i, j, k) in {0, 1, 2}^3 with 0 < i^2 + j^2 + k^2 < 5.06, the centre
  // all 26; every group falls at 1 g, and every particle-frame is counted once.
  EXPECT_EQ(r.count_by_neighbours[16], 8 * r.window);
  EXPECT_EQ(r.count_by_neighbours[26], r.window);
  int total = 0;
  for (std::size_t b = 0; b < r.count_by_neighbours.size(); ++b) {
    total += r.count_by_neighbours[b];
    if (r.count_by_neighbours[b] > 0) {
      EXPECT_NEAR(r.fall_by_neighbours[b] / r.count_by_neighbours[b], 1.0, 1e-4) << b;
    }
  }
  EXPECT_EQ(total, 27 * r.window);
  EXPECT_NEAR(r.separation, 0.0, 1e-4);  // every particle falls alike
  EXPECT_NEAR(r.relative_rms, 0.0, 1e-4);
  // A model that returns 0.6 g: c = 0.6, k = 0, and its rollout falls at 0.6 g too.
  const Eigen::Vector3d a6 = m.normalize_acceleration(Eigen::Vector3d(0, 0, 0.6 * g_frame));
  for (int d = 0; d < 3; ++d) m.params().view(bias)(0, d) = static_cast<float>(a6[d]);
  const FreeFallResponse r6 =
      free_fall_response(m, frames, nullptr, nullptr, c.features.container_lo, c.features.container_hi, gravity, 1e-4, 3);
  EXPECT_NEAR(r6.one_step, 0.6, 1e-4);
  EXPECT_NEAR(r6.history(), 0.0, 1e-4);
  EXPECT_NEAR(r6.rollout, 0.6, 1e-3);
}

// In a uniform expansion a = c (x - x0) every pair separates at c |x_i - x_j|; a rotation's
// relative accelerations are perpendicular to the pairs.
TEST(FreeFallResponse, NeighbourMotionMeasuresHowPairsSeparate) {
  const auto frames = ballistic(1, 0.0);
  const Positions& x = frames[0];
  const double c = 0.3, radius = 0.05;  // the lattice's 6 axis neighbours of 0.04
  const Positions a = c * (x.rowwise() - Eigen::RowVector3d(1, 2, 3));
  const NeighbourMotion m = neighbour_motion(x, a, radius);
  EXPECT_EQ(m.pairs, 54);  // 3 axes x 9 rows x 2 pairs in a 3 x 3 x 3 lattice
  EXPECT_NEAR(m.separation, c * 0.04, 1e-12);
  EXPECT_NEAR(m.relative_rms, c * 0.04, 1e-12);
  Positions spin(x.rows(), 3);  // a = omega x (x - x0) about z
  for (Eigen::Index i = 0; i < x.rows(); ++i) spin.row(i) << -(x(i, 1) - 0.44), x(i, 0) - 0.44, 0.0;
  const NeighbourMotion r = neighbour_motion(x, spin, radius);
  EXPECT_NEAR(r.separation, 0.0, 1e-12);
  EXPECT_GT(r.relative_rms, 0.01);
  EXPECT_EQ(neighbour_motion(x, a, 0.01).pairs, 0);
}

TEST(FreeFallResponse, ShortWindowsAreLeftOutAndShortTrajectoriesRefused) {
  const ModelConfig c = config();
  const Model<float> m(c);
  const Eigen::Vector3d gravity(0, 0, -9.81);
  const auto frames = ballistic(14, gravity.z() * c.dt * c.dt);  // a window of 8 frames
  EXPECT_EQ(free_fall_response(m, frames, nullptr, nullptr, c.features.container_lo, c.features.container_hi, gravity,
                               1e-4, 3, 10)
                .window,
            0);
  EXPECT_EQ(free_fall_response(m, frames, nullptr, nullptr, c.features.container_lo, c.features.container_hi, gravity,
                               1e-4, 3, 5)
                .window,
            8);
  EXPECT_THROW(free_fall_response(m, ballistic(7, -2e-4), nullptr, nullptr, c.features.container_lo,
                                  c.features.container_hi, gravity, 1e-4, 3),
               Error);
}

}  // namespace
}  // namespace surfsup::model
