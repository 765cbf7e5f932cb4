#include "model/features.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "core/error.h"
#include "tests/ad/expect_vjp.h"
#include "tests/model/scenes.h"

namespace surfsup::model {
namespace {

using ad::Mat;
using ad::ParamBuffer;

FeatureConfig config(FeatureMode mode, bool walls, bool taper = false, bool smooth = false, bool accel = false,
                     bool relative = false) {
  FeatureConfig c;
  c.relative_velocities = relative;
  c.sdf_gradient_taper = taper;
  c.smooth_clip = smooth;
  c.history_accelerations = accel;
  c.acc_scale = Eigen::Vector3d(2e-4, 3e-4, 5e-4);
  c.mode = mode;
  c.radius = 0.1;
  c.vel_mean = Eigen::Vector3d(1e-3, -2e-3, 0.5e-3);
  c.vel_std = Eigen::Vector3d(4e-3, 5e-3, 6e-3);
  c.wall_features = walls;
  c.container_lo = Eigen::Vector3d(0.0, 0.0, 0.0);
  c.container_hi = Eigen::Vector3d(0.5, 0.6, 0.7);
  return c;
}

TEST(FeatureMode, RoundTripsThroughItsName) {
  for (const FeatureMode m : {FeatureMode::kSurfsup, FeatureMode::kGnsBaseline}) {
    EXPECT_EQ(parse_feature_mode(to_string(m)), m);
  }
  EXPECT_EQ(to_string(FeatureMode::kGnsBaseline), "gns_baseline");
  EXPECT_THROW(parse_feature_mode("gns"), Error);
}

TEST(Features, LayoutFollowsModeAndWalls) {
  const NodeFeatureLayout s = FeatureBuilder(config(FeatureMode::kSurfsup, true)).layout();
  EXPECT_EQ(s.velocities, 0);
  EXPECT_EQ(s.walls, 15);
  EXPECT_EQ(s.sdf, 21);
  EXPECT_EQ(s.types, -1);
  EXPECT_EQ(s.dim, 25);
  const NodeFeatureLayout s_nw = FeatureBuilder(config(FeatureMode::kSurfsup, false)).layout();
  EXPECT_EQ(s_nw.walls, -1);
  EXPECT_EQ(s_nw.sdf, 15);
  EXPECT_EQ(s_nw.dim, 19);
  const NodeFeatureLayout b = FeatureBuilder(config(FeatureMode::kGnsBaseline, true)).layout();
  EXPECT_EQ(b.sdf, -1);
  EXPECT_EQ(b.types, 21);
  EXPECT_EQ(b.dim, 23);
  // history_accelerations: 3 (5 - 1) columns after the velocities, the rest shifted.
  const NodeFeatureLayout a = FeatureBuilder(config(FeatureMode::kSurfsup, true, false, false, true)).layout();
  EXPECT_EQ(a.accelerations, 15);
  EXPECT_EQ(a.walls, 27);
  EXPECT_EQ(a.sdf, 33);
  EXPECT_EQ(a.dim, 37);
  EXPECT_EQ(s.accelerations, -1);
}

// A particle falling at a constant a per frame^2: every acceleration feature is a / acc_scale,
// whatever its velocity; the velocity features are unchanged by the flag.
TEST(Features, HistoryAccelerationsByHand) {
  const FeatureConfig c = config(FeatureMode::kSurfsup, false, false, false, true);
  const FeatureBuilder fb(c), plain(config(FeatureMode::kSurfsup, false));
  const Eigen::RowVector3d a(1e-4, -2e-4, -2.45e-4), v0(3e-3, 0.0, -1e-3), p0(0.2, 0.3, 0.4);
  std::vector<Positions> history;
  for (int k = 0; k <= c.num_velocities; ++k) history.push_back(Positions(p0 + k * v0 + 0.5 * k * (k - 1) * a));
  const Eigen::VectorXd F = Eigen::VectorXd::Constant(1, 0.5);
  const Positions grad = Positions::Zero(1, 3);
  const Graph g = radius_graph(history.back(), 0.1);
  Mat<double> node(1, fb.node_dim()), edge(g.num_edges(), kEdgeFeatureDim), node0(1, plain.node_dim());
  fb.forward<double>({history, &F, &grad, {}}, g, node, edge);
  plain.forward<double>({history, &F, &grad, {}}, g, node0, edge);
  for (int k = 0; k + 1 < c.num_velocities; ++k)
    for (int d = 0; d < 3; ++d) EXPECT_NEAR(node(0, 15 + 3 * k + d), a[d] / c.acc_scale[d], 1e-9) << k << " " << d;
  EXPECT_EQ(node.leftCols(15), node0.leftCols(15));
  EXPECT_EQ(node.rightCols(4), node0.rightCols(4));
  FeatureConfig bad = c;
  bad.acc_scale[2] = 0;
  EXPECT_THROW(FeatureBuilder{bad}, Error);
  bad = c;
  bad.num_velocities = 1;
  EXPECT_THROW(FeatureBuilder{bad}, Error);
}

TEST(Features, ConfigIsValidated) {
  FeatureConfig c = config(FeatureMode::kSurfsup, true);
  c.radius = 0;
  EXPECT_THROW(FeatureBuilder{c}, Error);
  c = config(FeatureMode::kSurfsup, true);
  c.vel_std[1] = 0;
  EXPECT_THROW(FeatureBuilder{c}, Error);
  c = config(FeatureMode::kSurfsup, true);
  c.num_velocities = 0;
  EXPECT_THROW(FeatureBuilder{c}, Error);
  c = config(FeatureMode::kSurfsup, true);
  c.container_hi[2] = c.container_lo[2];
  EXPECT_THROW(FeatureBuilder{c}, Error);
  c.wall_features = false;  // the container is not used then
  EXPECT_NO_THROW(FeatureBuilder{c});
}

// Two particles, values written out by hand.
TEST(Features, ForwardValuesByHand) {
  const FeatureConfig c = config(FeatureMode::kSurfsup, true);
  const FeatureBuilder fb(c);
  std::vector<Positions> history(6, Positions(2, 3));
  for (int k = 0; k < 6; ++k) {
    history[static_cast<std::size_t>(k)].row(0) << 0.05 + 0.01 * k, 0.3, 0.65;  // moves +x
    history[static_cast<std::size_t>(k)].row(1) << 0.10 + 0.01 * k, 0.3, 0.25;
  }
  const Eigen::VectorXd F = (Eigen::VectorXd(2) << 0.03, -0.5).finished();
  const Positions grad = (Positions(2, 3) << 0, 0, 1, 1, 0, 0).finished();
  Graph g{2, {0, 1}, {1, 1}};
  Mat<double> node(2, fb.node_dim()), edge(2, kEdgeFeatureDim);
  fb.forward<double>({history, &F, &grad, {}}, g, node, edge);

  const double r = c.radius;
  for (int k = 0; k < 5; ++k) {
    EXPECT_NEAR(node(0, 3 * k + 0), (0.01 - 1e-3) / 4e-3, 1e-12);
    EXPECT_NEAR(node(0, 3 * k + 1), (0.0 + 2e-3) / 5e-3, 1e-12);
    EXPECT_NEAR(node(0, 3 * k + 2), (0.0 - 0.5e-3) / 6e-3, 1e-12);
  }
  // Particle 0 at (0.10, 0.3, 0.65): lower walls 1, 3 -> 1, 6.5 -> 1; upper (0.4, 0.3, 0.05) / R.
  const double expect_walls[6] = {1.0, 1.0, 1.0, 1.0, 1.0, 0.05 / r};
  for (int d = 0; d < 6; ++d) EXPECT_NEAR(node(0, 15 + d), expect_walls[d], 1e-12) << d;
  EXPECT_NEAR(node(0, 21), 0.3, 1e-12);
  EXPECT_NEAR(node(1, 21), -1.0, 0);  // clipped
  EXPECT_EQ(node.row(0).tail(3), Eigen::RowVector3d(0, 0, 1));
  EXPECT_EQ(node.row(1).tail(3), Eigen::RowVector3d(1, 0, 0));
  // Edge 0: sender 0 -> receiver 1, d = (-0.05, 0, 0.4) / R; edge 1 is the self-edge.
  EXPECT_NEAR(edge(0, 0), -0.5, 1e-12);
  EXPECT_NEAR(edge(0, 2), 4.0, 1e-12);
  EXPECT_NEAR(edge(0, 3), std::sqrt(0.25 + 16.0), 1e-12);
  EXPECT_EQ(edge.row(1), Eigen::RowVector4d::Zero());
}

// sdf_gradient_taper: grad F times s(F / R) = 1 - 3x^2 + 2x^3 on [0, 1], 1 inside, 0 beyond R.
TEST(Features, TaperScalesTheGradientByHand) {
  const FeatureBuilder fb(config(FeatureMode::kSurfsup, true, true));
  std::vector<Positions> history(6, Positions::Constant(3, 3, 0.2));
  const Eigen::VectorXd F = (Eigen::VectorXd(3) << 0.03, -0.5, 0.1).finished();
  const Positions grad = (Positions(3, 3) << 0, 0, 1, 1, 0, 0, 0, 0.6, 0.8).finished();
  const Graph g{3, {0, 1, 2}, {0, 1, 2}};
  Mat<double> node(3, fb.node_dim()), edge(3, kEdgeFeatureDim);
  fb.forward<double>({history, &F, &grad, {}}, g, node, edge);
  EXPECT_NEAR(node(0, 21), 0.3, 1e-12);
  EXPECT_NEAR(node(0, 24), 1 - 0.09 * 2.4, 1e-12);  // x = 0.3
  EXPECT_EQ(node.row(0).segment(22, 2), Eigen::RowVector2d::Zero());
  EXPECT_EQ(node.row(1).tail(3), Eigen::RowVector3d(1, 0, 0));  // inside: untouched
  EXPECT_EQ(node(2, 21), 1.0);
  EXPECT_EQ(node.row(2).tail(3), Eigen::RowVector3d::Zero());  // at F = R: nothing of the surface
}

// smooth_clip: x + x^2 - x^3 on [0, 1] for F / R and the wall distances / R, as the clip elsewhere.
TEST(Features, SmoothClipByHand) {
  const FeatureBuilder fb(config(FeatureMode::kSurfsup, true, true, true));
  // One particle at (0.03, 0.3, 0.65) in [0, 0.5] x [0, 0.6] x [0, 0.7], R = 0.1.
  std::vector<Positions> history(6, (Positions(3, 3) << 0.03, 0.3, 0.65, 0.2, 0.2, 0.2, 0.2, 0.2, 0.2).finished());
  const Eigen::VectorXd F = (Eigen::VectorXd(3) << 0.05, -0.05, 0.2).finished();
  const Positions grad = (Positions(3, 3) << 0, 0, 1, 1, 0, 0, 0, 0.6, 0.8).finished();
  const Graph g{3, {0, 1, 2}, {0, 1, 2}};
  Mat<double> node(3, fb.node_dim()), edge(3, kEdgeFeatureDim);
  fb.forward<double>({history, &F, &grad, {}}, g, node, edge);
  const auto smooth = [](double x) { return x + x * x - x * x * x; };
  const NodeFeatureLayout& l = fb.layout();
  EXPECT_NEAR(node(0, l.walls + 0), smooth(0.3), 1e-12);   // x - lo = 0.03
  EXPECT_EQ(node(0, l.walls + 1), 1.0);                     // y - lo = 0.3 > R
  EXPECT_NEAR(node(0, l.walls + 5), smooth(0.5), 1e-12);   // hi - z = 0.05
  EXPECT_NEAR(node(0, l.sdf), smooth(0.5), 1e-12);
  EXPECT_NEAR(node(1, l.sdf), -0.5, 1e-12);                 // inside: linear, as the clip
  EXPECT_EQ(node(2, l.sdf), 1.0);
  // Near R the smooth feature is flat: 1 - g(1 - e) = e^2 + O(e^3), where the clip gives e.
  EXPECT_NEAR(1 - smooth(0.999), 2e-6, 1e-7);
}

TEST(Features, BaselineWritesOneHotTypes) {
  const FeatureBuilder fb(config(FeatureMode::kGnsBaseline, false));
  const std::vector<Positions> history = test::random_history(3, 6, 0.1, 0.3, 1e-3, 1);
  const std::vector<ParticleType> types = {ParticleType::kSurface, ParticleType::kFluid, ParticleType::kSurface};
  const Graph g = radius_graph(history.back(), 0.1);
  Mat<float> node(3, fb.node_dim()), edge(g.num_edges(), kEdgeFeatureDim);
  fb.forward<float>({history, nullptr, nullptr, types}, g, node, edge);
  EXPECT_EQ(node.row(0).tail(2), Eigen::RowVector2f(0, 1));
  EXPECT_EQ(node.row(1).tail(2), Eigen::RowVector2f(1, 0));
  EXPECT_EQ(node.row(2).tail(2), Eigen::RowVector2f(0, 1));
  const std::vector<ParticleType> bad = {ParticleType::kFluid, ParticleType{7}, ParticleType::kFluid};
  EXPECT_THROW(fb.forward<float>({history, nullptr, nullptr, bad}, g, node, edge), Error);
  EXPECT_THROW(fb.forward<float>({history, nullptr, nullptr, {}}, g, node, edge), Error);
}

TEST(Features, InputsAreChecked) {
  const FeatureBuilder fb(config(FeatureMode::kSurfsup, true));
  std::vector<Positions> history = test::random_history(4, 6, 0.1, 0.3, 1e-3, 2);
  const test::SdfSample s = test::sphere_sdf(history.back());
  const Graph g = radius_graph(history.back(), 0.1);
  Mat<double> node(4, fb.node_dim()), edge(g.num_edges(), kEdgeFeatureDim);
  EXPECT_NO_THROW(fb.forward<double>({history, &s.values, &s.gradients, {}}, g, node, edge));
  EXPECT_THROW(fb.forward<double>({history, nullptr, &s.gradients, {}}, g, node, edge), Error);
  EXPECT_THROW(fb.forward<double>({std::span(history).first(5), &s.values, &s.gradients, {}}, g, node, edge), Error);
  Mat<double> short_node(3, fb.node_dim());
  EXPECT_THROW(fb.forward<double>({history, &s.values, &s.gradients, {}}, g, short_node, edge), Error);
  history[2] = Positions::Zero(3, 3);
  EXPECT_THROW(fb.forward<double>({history, &s.values, &s.gradients, {}}, g, node, edge), Error);
}

// History frames, F and grad F as slices of one buffer, so each gets its own gradient check.
struct FeatureCase {
  FeatureBuilder fb;
  ParamBuffer<double> at;
  std::vector<ad::Index> frames;
  ad::Index f = -1, grad = -1;
  std::vector<ParticleType> types;
  Graph graph;
  ad::Index n = 0;

  FeatureCase(FeatureMode mode, bool walls, bool taper = false, bool smooth = false, bool accel = false,
              bool relative = false)
      : FeatureCase(config(mode, walls, taper, smooth, accel, relative)) {}
  explicit FeatureCase(const FeatureConfig& config) : fb(config) {
    const FeatureMode mode = config.mode;
    const bool scaled = config.sdf_gradient_taper || config.smooth_clip || config.relative_velocities;
    // Particles in [-0.05, 0.55]^3 around a container of [0, 0.5] x [0, 0.6] x [0, 0.7] and R 0.1:
    // some wall features are clipped, some not; F / R spans beyond [-1, 1] as well.
    const std::vector<Positions> history = test::random_history(24, 6, -0.05, 0.6, 4e-3, 17);
    n = history[0].rows();
    for (std::size_t k = 0; k < history.size(); ++k) {
      frames.push_back(at.add("history_" + std::to_string(k), n, 3));
      at.view(frames.back()) = history[k];
    }
    graph = radius_graph(history.back(), 0.25);
    if (mode == FeatureMode::kSurfsup) {
      const test::SdfSample s = test::sphere_sdf(history.back());
      f = at.add("F", n, 1);
      grad = at.add("grad_F", n, 3);
      // The features take F and grad F as independent inputs; with the taper or the smooth clip
      // F is scaled so that many particles fall in their range (0, R).
      at.view(f) = scaled ? Eigen::VectorXd(0.25 * s.values) : s.values;
      at.view(grad) = s.gradients;
    } else {
      for (ad::Index i = 0; i < n; ++i) types.push_back(i % 3 ? ParticleType::kFluid : ParticleType::kSurface);
    }
  }

  struct Unpacked {
    std::vector<Positions> history;
    Eigen::VectorXd F;
    Positions grad;
  };
  Unpacked unpack(const ParamBuffer<double>& p) const {
    Unpacked u;
    for (const ad::Index k : frames) u.history.push_back(p.view(k));
    if (f >= 0) {
      u.F = p.view(f).col(0);
      u.grad = p.view(grad);
    }
    return u;
  }
  FeatureInputs inputs(const Unpacked& u) const {
    if (f >= 0) return {u.history, &u.F, &u.grad, {}};
    return {u.history, nullptr, nullptr, types};
  }
  Eigen::VectorXd forward(const ParamBuffer<double>& p) const {
    const Unpacked u = unpack(p);
    Mat<double> node(n, fb.node_dim()), edge(graph.num_edges(), fb.edge_dim());
    fb.forward<double>(inputs(u), graph, node, edge);
    Eigen::VectorXd out(node.size() + edge.size());
    out << ad::test::flat(node), ad::test::flat(edge);
    return out;
  }
  void vjp(const ParamBuffer<double>& p, const Eigen::VectorXd& w, ParamBuffer<double>& g) const {
    const Unpacked u = unpack(p);
    const ad::Index node_size = n * fb.node_dim();
    const Mat<double> dn = Eigen::Map<const Mat<double>>(w.data(), n, fb.node_dim());
    const Mat<double> de = Eigen::Map<const Mat<double>>(w.data() + node_size, graph.num_edges(), fb.edge_dim());
    std::vector<Positions> dh(frames.size(), Positions::Zero(n, 3));
    Eigen::VectorXd dF = Eigen::VectorXd::Zero(n);
    Positions dgrad = Positions::Zero(n, 3);
    fb.vjp<double>(inputs(u), graph, dn, de, {dh, f >= 0 ? &dF : nullptr, f >= 0 ? &dgrad : nullptr});
    for (std::size_t k = 0; k < frames.size(); ++k) g.view(frames[k]) += dh[k];
    if (f >= 0) {
      g.view(f) += dF;
      g.view(grad) += dgrad;
    }
  }
};

class FeatureVjpTest : public ::testing::TestWithParam<std::tuple<FeatureMode, bool>> {};

TEST_P(FeatureVjpTest, MatchesFiniteDifferences) {
  const auto [mode, walls] = GetParam();
  const FeatureCase c(mode, walls);
  ASSERT_GT(c.graph.num_edges(), 3 * c.n);
  ad::GradcheckOptions options;
  options.rel_step = 1e-6;  // the test point must not straddle a clip end within the stencil
  ad::test::expect_vjp_matches_fd(
      c.at, [&](const ParamBuffer<double>& p) { return c.forward(p); },
      [&](const ParamBuffer<double>& p, const Eigen::VectorXd& w, ParamBuffer<double>& g) { c.vjp(p, w, g); },
      options);
}

TEST_P(FeatureVjpTest, VjpAdds) {
  const auto [mode, walls] = GetParam();
  const FeatureCase c(mode, walls);
  ad::test::expect_vjp_adds(c.at, c.forward(c.at).size(),
                            [&](const ParamBuffer<double>& p, const Eigen::VectorXd& w, ParamBuffer<double>& g) {
                              c.vjp(p, w, g);
                            });
}

INSTANTIATE_TEST_SUITE_P(Modes, FeatureVjpTest,
                         ::testing::Combine(::testing::Values(FeatureMode::kSurfsup, FeatureMode::kGnsBaseline),
                                            ::testing::Bool()),
                         [](const auto& info) {
                           return std::string(to_string(std::get<0>(info.param))) +
                                  (std::get<1>(info.param) ? "_walls" : "_no_walls");
                         });

// The VJP against central differences with most particles in (0, R) of F, where the taper and
// the smooth clip act.
void expect_vjp_at_case_matches_fd(const FeatureCase& c) {
  ad::GradcheckOptions options;
  options.rel_step = 1e-6;
  ad::test::expect_vjp_matches_fd(
      c.at, [&](const ParamBuffer<double>& p) { return c.forward(p); },
      [&](const ParamBuffer<double>& p, const Eigen::VectorXd& w, ParamBuffer<double>& g) { c.vjp(p, w, g); },
      options);
}

void expect_vjp_in_range_matches_fd(const FeatureCase& c) {
  const FeatureCase::Unpacked u = c.unpack(c.at);
  const double r = c.fb.config().radius;
  ASSERT_GE((u.F.array() > 0 && u.F.array() < r).count(), 3) << "too few particles in (0, R) for the check to mean anything";
  expect_vjp_at_case_matches_fd(c);
}

TEST(Features, TaperedGradientVjpMatchesFiniteDifferences) {
  expect_vjp_in_range_matches_fd(FeatureCase(FeatureMode::kSurfsup, true, true));
}

TEST(Features, SmoothClipVjpMatchesFiniteDifferences) {
  expect_vjp_in_range_matches_fd(FeatureCase(FeatureMode::kSurfsup, true, true, true));
}

TEST(Features, HistoryAccelerationsVjpMatchesFiniteDifferences) {
  for (const FeatureMode mode : {FeatureMode::kSurfsup, FeatureMode::kGnsBaseline}) {
    const FeatureCase c(mode, true, mode == FeatureMode::kSurfsup, true, true);
    expect_vjp_at_case_matches_fd(c);
    ad::test::expect_vjp_adds(c.at, c.forward(c.at).size(),
                              [&](const ParamBuffer<double>& p, const Eigen::VectorXd& w, ParamBuffer<double>& g) {
                                c.vjp(p, w, g);
                              });
  }
}

TEST(Features, RelativeVelocitiesVjpMatchesFiniteDifferences) {
  for (const FeatureMode mode : {FeatureMode::kSurfsup, FeatureMode::kGnsBaseline}) {
    const FeatureCase c(mode, true, mode == FeatureMode::kSurfsup, true, false, true);
    EXPECT_EQ(c.fb.edge_dim(), kEdgeFeatureDim + 3 * 5);
    if (mode == FeatureMode::kSurfsup) expect_vjp_in_range_matches_fd(c);
    else expect_vjp_at_case_matches_fd(c);
    ad::test::expect_vjp_adds(c.at, c.forward(c.at).size(),
                              [&](const ParamBuffer<double>& p, const Eigen::VectorXd& w, ParamBuffer<double>& g) {
                                c.vjp(p, w, g);
                              });
  }
}

// nearness_onset: the nearness column and the velocities it weights, against central differences
// with particles on both sides of the onset and of R.
TEST(Features, NearnessOnsetVjpMatchesFiniteDifferences) {
  for (const FeatureMode mode : {FeatureMode::kSurfsup, FeatureMode::kGnsBaseline}) {
    FeatureConfig c = config(mode, true, mode == FeatureMode::kSurfsup, true, false, true);
    c.nearness_feature = true;
    c.nearness_onset = 0.5;
    const FeatureCase fc(c);
    if (mode == FeatureMode::kSurfsup) {
      const FeatureCase::Unpacked u = fc.unpack(fc.at);
      EXPECT_GE((u.F.array() > 0 && u.F.array() < 0.5 * c.radius).count(), 2);
      EXPECT_GE((u.F.array() > 0.5 * c.radius && u.F.array() < c.radius).count(), 2);
    }
    expect_vjp_at_case_matches_fd(fc);
  }
}

// contact_normals: the contact block against central differences (positions through the walls, F
// and grad F through the SDF term), in both modes.
TEST(Features, ContactNormalsVjpMatchesFiniteDifferences) {
  for (const FeatureMode mode : {FeatureMode::kSurfsup, FeatureMode::kGnsBaseline}) {
    FeatureConfig c = config(mode, true, mode == FeatureMode::kSurfsup, true, false, true);
    c.nearness_feature = true;
    c.contact_normals = true;
    c.nearness_onset = 0.3;
    const FeatureCase fc(c);
    EXPECT_EQ(fc.fb.layout().contact, fc.fb.layout().nearness + 1);
    EXPECT_EQ(fc.fb.node_dim(), fc.fb.layout().contact + 6);
    expect_vjp_at_case_matches_fd(fc);
    ad::test::expect_vjp_adds(fc.at, fc.forward(fc.at).size(),
                              [&](const ParamBuffer<double>& p, const Eigen::VectorXd& w, ParamBuffer<double>& g) {
                                fc.vjp(p, w, g);
                              });
  }
}

// Two particles in the unit container for the contact blocks by hand (R = 0.1): particle 0 0.03
// from the x = 0 wall and 0.11 from y = 1 (beyond R), F = 0.05 with g = (0, 0.6, 0.8), moving
// `last_step` in the last frame; particle 1 far from everything, at rest.
struct TwoParticles {
  FeatureConfig c;
  Mat<double> node;
  explicit TwoParticles(FeatureConfig config, const Eigen::RowVector3d& last_step = Eigen::RowVector3d::Zero())
      : c(std::move(config)) {
    c.nearness_feature = true;
    c.container_hi = Eigen::Vector3d(1, 1, 1);
    const FeatureBuilder fb(c);
    std::vector<Positions> history(c.num_velocities + 1, Positions(2, 3));
    for (auto& h : history) h << 0.03, 0.89, 0.5, 0.5, 0.5, 0.5;
    history[c.num_velocities - 1].row(0) -= last_step;
    const Eigen::VectorXd F = Eigen::Vector2d(0.05, 0.5);
    Positions G(2, 3);
    G << 0, 0.6, 0.8, 0, 0, 1;
    const Graph g = radius_graph(history.back(), 0.01);
    node.resize(2, fb.node_dim());
    Mat<double> edge(g.num_edges(), fb.edge_dim());
    fb.forward<double>({history, &F, &G, {}}, g, node, edge);
  }
};

// The contact block by hand: C = sum_walls t_a(x_k) n_k n_k^T + t_a(F / R) g g^T.
TEST(Features, ContactNormalsByHand) {
  FeatureConfig c = config(FeatureMode::kSurfsup, true, true, true, false, true);
  c.contact_normals = true;
  const TwoParticles two(c);
  const Mat<double>& node = two.node;
  const FeatureBuilder fb(two.c);
  const auto t = [](double x) { return x >= 1 ? 0.0 : 1 - x * x * (3 - 2 * x); };
  const double wx = t(0.3), es = t(0.5);
  const Eigen::Index k = fb.layout().contact;
  Eigen::Matrix<double, 1, 6> expected;
  expected << wx, es * 0.36, es * 0.64, 0, 0, es * 0.48;
  EXPECT_LT((node.row(0).segment(k, 6) - expected).cwiseAbs().maxCoeff(), 1e-12) << node.row(0).segment(k, 6);
  EXPECT_EQ(node.row(1).segment(k, 6), Eigen::RowVectorXd::Zero(6));
}

// contact_head: the contact slots against central differences (t through the walls and F, n
// through grad F, v_n through the last two frames and grad F), in both modes; the slots are the
// last block, 7 of them with the surface, 6 without.
TEST(Features, ContactHeadVjpMatchesFiniteDifferences) {
  for (const FeatureMode mode : {FeatureMode::kSurfsup, FeatureMode::kGnsBaseline}) {
    FeatureConfig c = config(mode, true, mode == FeatureMode::kSurfsup, true, false, true);
    c.nearness_feature = true;
    c.contact_head = true;
    c.nearness_onset = 0.3;
    const FeatureCase fc(c);
    const Eigen::Index slots = mode == FeatureMode::kSurfsup ? 7 : 6;
    EXPECT_EQ(fc.fb.layout().num_contact_slots, slots);
    EXPECT_EQ(fc.fb.layout().contact_slots, fc.fb.layout().nearness + 1);
    EXPECT_EQ(fc.fb.node_dim(), fc.fb.layout().contact_slots + kContactSlotWidth * slots);
    expect_vjp_at_case_matches_fd(fc);
    ad::test::expect_vjp_adds(fc.at, fc.forward(fc.at).size(),
                              [&](const ParamBuffer<double>& p, const Eigen::VectorXd& w, ParamBuffer<double>& g) {
                                fc.vjp(p, w, g);
                              });
  }
  FeatureConfig both = config(FeatureMode::kSurfsup, true);
  both.contact_head = both.contact_normals = true;
  EXPECT_THROW(both.validate(), Error);
}

// The contact slots by hand: (t, n, v . n / mean(vel_std)) per wall, then the surface.
TEST(Features, ContactHeadSlotsByHand) {
  FeatureConfig c = config(FeatureMode::kSurfsup, true, true, true, false, true);
  c.contact_head = true;
  const TwoParticles two(c, Eigen::RowVector3d(1e-3, -2e-3, 3e-3));  // particle 0 moves (1, -2, 3) mm
  const Mat<double>& node = two.node;
  const FeatureBuilder fb(two.c);
  const auto t = [](double x) { return x >= 1 ? 0.0 : 1 - x * x * (3 - 2 * x); };
  const double sigma = c.vel_std.mean();
  const Eigen::Index k = fb.layout().contact_slots;
  const auto slot = [&](Eigen::Index i, int a) { return node.row(i).segment(k + kContactSlotWidth * a, kContactSlotWidth); };
  Eigen::Matrix<double, 1, 5> lower_x, upper_y, surface;
  lower_x << t(0.3), 1, 0, 0, 1e-3 / sigma;
  upper_y << 0, 0, -1, 0, 2e-3 / sigma;
  surface << t(0.5), 0, 0.6, 0.8, (-1.2e-3 + 2.4e-3) / sigma;
  EXPECT_LT((slot(0, 0) - lower_x).cwiseAbs().maxCoeff(), 1e-12) << slot(0, 0);
  EXPECT_LT((slot(0, 4) - upper_y).cwiseAbs().maxCoeff(), 1e-12) << slot(0, 4);
  EXPECT_LT((slot(0, 6) - surface).cwiseAbs().maxCoeff(), 1e-12) << slot(0, 6);
  for (int a = 0; a < 7; ++a) EXPECT_EQ(slot(1, a)[0], 0.0) << "slot " << a;
}

// The nearness ramp by hand: one wall (x lower) within reach, R = 0.1, onset a = 0.5: 1 up to a R,
// 1 - smoothstep((x - a) / (1 - a)) to R, 0 beyond; with a = 0 the taper itself.
TEST(Features, NearnessOnsetByHand) {
  for (const double a : {0.0, 0.5}) {
    FeatureConfig c = config(FeatureMode::kGnsBaseline, true, false, true, false, true);
    c.nearness_feature = true;
    c.nearness_onset = a;
    c.container_hi = Eigen::Vector3d(1, 1, 1);
    const FeatureBuilder fb(c);
    const std::vector<double> xs = {0.0, 0.03, 0.05, 0.075, 0.09, 0.1, 0.2};
    std::vector<Positions> history(c.num_velocities + 1, Positions(xs.size(), 3));
    for (auto& h : history)
      for (std::size_t i = 0; i < xs.size(); ++i) h.row(i) << xs[i], 0.5, 0.5;
    const Graph g = radius_graph(history.back(), 0.01);
    const std::vector<ParticleType> types(xs.size(), ParticleType::kFluid);
    Mat<double> node(xs.size(), fb.node_dim()), edge(g.num_edges(), fb.edge_dim());
    fb.forward<double>({history, nullptr, nullptr, types}, g, node, edge);
    for (std::size_t i = 0; i < xs.size(); ++i) {
      const double x = xs[i] / c.radius;
      const double t = std::clamp((x - a) / (1 - a), 0.0, 1.0);
      const double expected = x <= a ? 1.0 : 1 - t * t * (3 - 2 * t);
      EXPECT_NEAR(node(i, fb.layout().nearness), expected, 1e-12) << "a " << a << ", x " << xs[i];
    }
  }
  FeatureConfig bad = config(FeatureMode::kGnsBaseline, true);
  for (const double a : {-0.1, 1.0, std::nan("")}) {
    bad.nearness_onset = a;
    EXPECT_THROW(bad.validate(), Error) << a;
  }
}

// relative_velocities: the same block seen from a frame moving uniformly (every velocity + dv)
// gives the same features at every node farther than R from the solid and the walls, and the
// same edges everywhere; a node within R sees the change, weighted by its nearness.
TEST(Features, RelativeVelocitiesAreTheSameInEveryUniformlyMovingFrame) {
  const FeatureConfig c = config(FeatureMode::kSurfsup, true, true, true, false, true);
  const FeatureBuilder fb(c);
  std::vector<Positions> history = test::random_history(40, 6, 0.05, 0.45, 3e-3, 5);
  const Graph g = radius_graph(history.back(), 0.1);
  test::SdfSample s = test::sphere_sdf(history.back());
  s.values *= 0.5;  // some particles within R of the "surface", most beyond
  Mat<double> node(40, fb.node_dim()), edge(g.num_edges(), fb.edge_dim());
  fb.forward<double>({history, &s.values, &s.gradients, {}}, g, node, edge);
  // The moving frame: the current positions as they are, every earlier frame shifted back.
  const Eigen::RowVector3d dv(2e-3, -1e-3, -5e-3);
  std::vector<Positions> moved = history;
  for (std::size_t k = 0; k + 1 < moved.size(); ++k) moved[k].rowwise() -= static_cast<double>(moved.size() - 1 - k) * dv;
  Mat<double> node2(40, fb.node_dim()), edge2(g.num_edges(), fb.edge_dim());
  fb.forward<double>({moved, &s.values, &s.gradients, {}}, g, node2, edge2);
  EXPECT_LT((edge2 - edge).cwiseAbs().maxCoeff(), 1e-12);
  int far = 0, near = 0;
  for (Eigen::Index i = 0; i < 40; ++i) {
    const Eigen::RowVector3d p = history.back().row(i);
    const double wall = std::min((p - c.container_lo.transpose()).minCoeff(), (c.container_hi.transpose() - p).minCoeff());
    const double change = (node2.row(i) - node.row(i)).cwiseAbs().maxCoeff();
    if (s.values[i] >= c.radius && wall >= c.radius) {
      ++far;
      EXPECT_LT(change, 1e-12) << "node " << i;
      EXPECT_EQ(node.row(i).head(15), Eigen::RowVectorXd::Zero(15)) << "node " << i;  // no absolute velocity
    } else if (s.values[i] <= 0.5 * c.radius) {
      ++near;
      EXPECT_GT(change, 0.1) << "node " << i;
    }
  }
  EXPECT_GE(far, 3);
  EXPECT_GE(near, 3);
}

TEST(Features, FloatIsTheRoundedDouble) {
  const FeatureCase c(FeatureMode::kSurfsup, true);
  const FeatureCase::Unpacked u = c.unpack(c.at);
  Mat<double> nd(c.n, c.fb.node_dim()), ed(c.graph.num_edges(), kEdgeFeatureDim);
  Mat<float> nf(c.n, c.fb.node_dim()), ef(c.graph.num_edges(), kEdgeFeatureDim);
  c.fb.forward<double>(c.inputs(u), c.graph, nd, ed);
  c.fb.forward<float>(c.inputs(u), c.graph, nf, ef);
  EXPECT_EQ(nf, nd.cast<float>());
  EXPECT_EQ(ef, ed.cast<float>());
}

}  // namespace
}  // namespace surfsup::model
