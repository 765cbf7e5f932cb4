// Rollout metrics on hand-made inputs (model/metrics.h).
#include <cmath>

#include <gtest/gtest.h>

#include "core/error.h"
#include "model/metrics.h"
#include "sdf/primitives.h"

namespace surfsup::model {
namespace {

Positions cloud(std::initializer_list<Eigen::Vector3d> pts) {
  Positions p(static_cast<Eigen::Index>(pts.size()), 3);
  Eigen::Index i = 0;
  for (const auto& x : pts) p.row(i++) = x.transpose();
  return p;
}

TEST(Metrics, ChamferOfIdenticalCloudsIsZero) {
  const Positions a = cloud({{0, 0, 0}, {1, 0, 0}, {0, 2, 0}});
  Positions shuffled = a;
  shuffled.row(0).swap(shuffled.row(2));
  EXPECT_EQ(chamfer_distance(a, shuffled), 0.0);
}

TEST(Metrics, ChamferMatchesItsDefinition) {
  // a = {0, 3}, b = {1} on the x axis: a -> b mean (1 + 2) / 2 = 1.5; b -> a: 1. Sum 2.5.
  const Positions a = cloud({{0, 0, 0}, {3, 0, 0}});
  const Positions b = cloud({{1, 0, 0}});
  EXPECT_DOUBLE_EQ(mean_nearest_distance(a, b), 1.5);
  EXPECT_DOUBLE_EQ(mean_nearest_distance(b, a), 1.0);
  EXPECT_DOUBLE_EQ(chamfer_distance(a, b), 2.5);
  EXPECT_THROW(chamfer_distance(a, Positions(0, 3)), Error);
}

TEST(Metrics, CountsInsideParticlesAndTheirMeanF) {
  const sdf::Sphere s(1.0);
  MetricsAccumulator acc(&s, 0.1);
  // Frame 1: one particle 0.5 inside (F = -0.5), one outside. Frame 2: one 0.2 inside.
  acc.add_frame(cloud({{0.5, 0, 0}, {3, 0, 0}}), cloud({{1.05, 0, 0}, {3, 0, 0}}));
  acc.add_frame(cloud({{0, 0.8, 0}, {3, 0, 0}}), cloud({{0, 1.05, 0}, {3, 0, 0}}));
  const RolloutMetrics m = acc.result();
  EXPECT_EQ(m.frames, 2);
  EXPECT_EQ(m.inside, 2);
  EXPECT_NEAR(m.mean_f_inside, (-0.5 - 0.2) / 2, 1e-12);
  // Near-surface clouds (F < 0.1): frame 1 {(0.5,0,0)} vs {(1.05,0,0)}: 2 * 0.55; frame 2:
  // {(0,0.8,0)} vs {(0,1.05,0)}: 2 * 0.25. The far particles at x = 3 take no part.
  EXPECT_NEAR(m.chamfer_surface, 2 * 0.55 + 2 * 0.25, 1e-12);
  EXPECT_EQ(m.chamfer_surface_empty, 0);
  EXPECT_EQ(m.surface_missed, 0);
  EXPECT_EQ(m.surface_extra, 0);
  // Mean Chamfer over frames: frame 1 (0.55 + 0) / 2 each way = 0.275 * 2; frame 2 0.125 * 2.
  EXPECT_NEAR(m.mean_chamfer, (0.55 + 0.25) / 2, 1e-12);
}

TEST(Metrics, FramesWithoutNearSurfaceParticlesAreCountedApart) {
  const sdf::Sphere s(1.0);
  MetricsAccumulator acc(&s, 0.1);
  acc.add_frame(cloud({{3, 0, 0}}), cloud({{0, 1.05, 0}}));  // only the truth touches: missed
  acc.add_frame(cloud({{3, 0, 0}}), cloud({{0, 1.05, 0}}));
  acc.add_frame(cloud({{0, 1.05, 0}}), cloud({{3, 0, 0}}));  // only the prediction touches: extra
  acc.add_frame(cloud({{3, 0, 0}}), cloud({{0, 3, 0}}));     // neither
  const RolloutMetrics m = acc.result();
  EXPECT_EQ(m.chamfer_surface, 0.0);
  EXPECT_EQ(m.chamfer_surface_empty, 4);
  EXPECT_EQ(m.surface_missed, 2);
  EXPECT_EQ(m.surface_extra, 1);
  EXPECT_EQ(m.inside, 0);
  EXPECT_EQ(m.mean_f_inside, 0.0);
}

TEST(Metrics, PerFrameSeriesHoldEachFrameWithNaNWhereChamferSurfaceIsEmpty) {
  const sdf::Sphere s(1.0);
  MetricsAccumulator acc(&s, 0.1);
  // Frame 1: both clouds near the surface (Chamfer surface 2 * 0.55, Chamfer 2 * 0.275).
  acc.add_frame(cloud({{0.5, 0, 0}, {3, 0, 0}}), cloud({{1.05, 0, 0}, {3, 0, 0}}));
  // Frame 2: only the truth near it, so Chamfer surface skips it; one point each: Chamfer 2 |p - q|.
  acc.add_frame(cloud({{3, 0, 0}}), cloud({{0, 1.05, 0}}));
  const RolloutMetrics m = acc.result();
  ASSERT_EQ(m.chamfer_by_frame.size(), 2u);
  ASSERT_EQ(m.chamfer_surface_by_frame.size(), 2u);
  EXPECT_NEAR(m.chamfer_by_frame[0], 0.55, 1e-12);
  EXPECT_NEAR(m.chamfer_by_frame[1], 2 * std::sqrt(9.0 + 1.05 * 1.05), 1e-12);
  EXPECT_NEAR(m.chamfer_surface_by_frame[0], 1.1, 1e-12);
  EXPECT_TRUE(std::isnan(m.chamfer_surface_by_frame[1]));
  EXPECT_NEAR(m.mean_chamfer, (m.chamfer_by_frame[0] + m.chamfer_by_frame[1]) / 2, 1e-12);
  EXPECT_NEAR(m.chamfer_surface, m.chamfer_surface_by_frame[0], 1e-12);
  // Without a surface every Chamfer surface entry is NaN, one per frame.
  MetricsAccumulator bare(nullptr, 0.1);
  bare.add_frame(cloud({{0, 0, 0}}), cloud({{1, 0, 0}}));
  const RolloutMetrics b = bare.result();
  ASSERT_EQ(b.chamfer_surface_by_frame.size(), 1u);
  EXPECT_TRUE(std::isnan(b.chamfer_surface_by_frame[0]));
  EXPECT_DOUBLE_EQ(b.chamfer_by_frame[0], 2.0);
}

}  // namespace
}  // namespace surfsup::model
