// One learned step (model/simulator.h): the forward against its definition, and step_vjp against
// central finite differences in double (history and surface parameters, with and without the
// projection, SURFSUP and GNS baseline).
#include "model/simulator.h"

#include <optional>

#include <gtest/gtest.h>

#include <memory>
#include <random>

#include "../ad/expect_vjp.h"
#include "core/error.h"
#include "sdf/primitives.h"
#include "sdf/transform.h"
#include "tests/model/scenes.h"

namespace surfsup::model {
namespace {

ModelConfig small_config(FeatureMode mode = FeatureMode::kSurfsup) {
  ModelConfig c;
  c.features.mode = mode;
  c.features.radius = 0.045;
  c.features.vel_std = Eigen::Vector3d::Constant(5e-3);
  c.acc_std = Eigen::Vector3d(1e-4, 2e-4, 3e-4);
  c.acc_mean = Eigen::Vector3d(1e-5, 0, -2.45e-4);
  c.gnn = GnnConfig::small(FeatureBuilder(c.features).node_dim());
  c.gnn.latent = 16;
  c.gnn.message_passing = 2;
  return c;
}

// n particles in a 0.2 m cube around (0.5, 0.5, 0.33), moving with random velocities: with the
// sphere below, a good share of them sit inside it or within R of its surface.
std::vector<Positions> random_history(Eigen::Index n, int frames, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-0.1, 0.1), s(-4e-3, 4e-3);
  Positions base(n, 3), vel(n, 3);
  for (Eigen::Index i = 0; i < n; ++i) {
    base.row(i) << 0.5 + u(rng), 0.5 + u(rng), 0.33 + u(rng);
    vel.row(i) << s(rng), s(rng), s(rng);
  }
  std::vector<Positions> h;
  for (int k = 0; k < frames; ++k) h.push_back(base + static_cast<double>(k - frames + 1) * vel);
  return h;
}

sdf::SdfPtr sphere() {
  return std::make_shared<sdf::Transform>(std::make_shared<sdf::Sphere>(0.15), Eigen::Vector3d(0.5, 0.5, 0.2),
                                          Eigen::Vector3d(1, 0, 0), 0.2, 1.0);
}

// One step from the same history by a simulator without and one with the projection.
struct TwoSteps {
  Positions plain, projected;
  StepCounts plain_counts;
};
TwoSteps step_plain_and_projected(const Model<double>& model, const sdf::Sdf* surface,
                                  const std::vector<Positions>& h) {
  Simulator<double> plain(model, surface);
  Simulator<double> projected(model, surface, nullptr, {.project = true});
  TwoSteps s;
  plain.step(h, s.plain);
  projected.step(h, s.projected);
  s.plain_counts = plain.last_counts();
  return s;
}

TEST(Simulator, StepIsTheNetworkIntegratedAndProjected) {
  Model<double> model(small_config());
  model.init(1);
  const sdf::SdfPtr surface = sphere();
  const auto h = random_history(80, 6, 2);
  const auto [next, next_projected, counts] = step_plain_and_projected(model, surface.get(), h);

  // The definition, spelled out.
  Eigen::VectorXd F;
  Positions grad;
  surface->values_and_gradients(h.back(), F, grad);
  const Graph g = radius_graph(h.back(), model.config().features.radius);
  ad::Mat<double> node(80, model.features().node_dim()), edge(g.num_edges(), kEdgeFeatureDim), out(80, 3);
  model.features().forward<double>({h, &F, &grad, {}}, g, node, edge);
  GnnWorkspace<double> ws;
  model.gnn().forward(model.params(), node, edge, g, ws, out);
  Positions want(80, 3);
  for (Eigen::Index i = 0; i < 80; ++i) {
    want.row(i) = 2 * h[5].row(i) - h[4].row(i) +
                  model.denormalize_acceleration(out.row(i).transpose()).transpose();
  }
  EXPECT_LT((next - want).cwiseAbs().maxCoeff(), 1e-15);
  EXPECT_EQ(counts.nodes, 80);
  EXPECT_EQ(counts.edges, g.num_edges());

  surface->values_and_gradients(want, F, grad);
  int inside = 0;
  for (Eigen::Index i = 0; i < 80; ++i) {
    if (F[i] < 1e-6) {
      want.row(i) -= (F[i] - 1e-6) * grad.row(i);
      ++inside;
    }
  }
  EXPECT_GT(inside, 5);
  EXPECT_LT((next_projected - want).cwiseAbs().maxCoeff(), 1e-15);
  Eigen::VectorXd F_after;
  surface->values(next_projected, F_after);
  EXPECT_GT(F_after.minCoeff(), 1e-6 - 1e-12);  // a sphere's projection lands on its skin
}

TEST(Simulator, ProjectionKeepsParticlesInTheContainer) {
  // The container's x = hi wall at 0.57 cuts through the cloud (x in [0.4, 0.6]).
  ModelConfig config = small_config();
  config.features.container_hi.x() = 0.57;
  Model<double> model(config);
  model.init(1);
  const sdf::SdfPtr surface = sphere();
  const auto h = random_history(80, 6, 2);
  auto [next, next_projected, counts] = step_plain_and_projected(model, surface.get(), h);
  const double skin = SimulatorOptions{}.projection_skin;
  Eigen::VectorXd F;
  surface->values(next, F);
  int clamped = 0;
  for (Eigen::Index i = 0; i < 80; ++i) {
    EXPECT_LE(next_projected(i, 0), 0.57 - skin);
    if (F[i] < skin) continue;  // also projected onto the sphere (StepIsTheNetworkIntegratedAndProjected)
    Eigen::RowVector3d want = next.row(i);
    if (want[0] > 0.57 - skin) {
      want[0] = 0.57 - skin;
      ++clamped;
    }
    EXPECT_EQ(Eigen::RowVector3d(next_projected.row(i)), want);
  }
  EXPECT_GT(clamped, 3);

  // Without a surface the container is still projected onto.
  Simulator<double> no_surface(model, nullptr, nullptr, {.project = true});
  no_surface.step(h, next_projected);
  EXPECT_LE(next_projected.col(0).maxCoeff(), 0.57 - skin);
}

TEST(Simulator, BaselineStepEqualsTheNetworkOverAllSurfaceParticles) {
  Model<double> model(small_config(FeatureMode::kGnsBaseline));
  model.init(3);
  const sdf::SdfPtr surface = sphere();
  const auto h = random_history(60, 6, 7);
  // 300 surface particles over the whole unit cube: most lie farther than R from the fluid.
  Positions particles = test::random_history(300, 1, 0.0, 1.0, 0.0, 8)[0];
  Simulator<double> sim(model, surface.get(), &particles);
  Positions next;
  sim.step(h, next);

  // Every surface particle a node (the unpruned graph; no surface-surface pair).
  const Eigen::Index n = 60, m = particles.rows();
  std::vector<Positions> nodes;
  for (const Positions& f : h) {
    Positions all(n + m, 3);
    all << f, particles;
    nodes.push_back(all);
  }
  Graph g;
  RadiusGraphBuilder().build(nodes.back(), model.config().features.radius, g, static_cast<std::int32_t>(n));
  std::vector<ParticleType> types(static_cast<std::size_t>(n + m), ParticleType::kSurface);
  std::fill_n(types.begin(), n, ParticleType::kFluid);
  ad::Mat<double> node(n + m, model.features().node_dim()), edge(g.num_edges(), kEdgeFeatureDim), out(n + m, 3);
  model.features().forward<double>({nodes, nullptr, nullptr, types}, g, node, edge);
  GnnWorkspace<double> ws;
  model.gnn().forward(model.params(), node, edge, g, ws, out);
  Positions want(n, 3);
  for (Eigen::Index i = 0; i < n; ++i) {
    want.row(i) = 2 * h[5].row(i) - h[4].row(i) + model.denormalize_acceleration(out.row(i).transpose()).transpose();
  }
  EXPECT_LT((next - want).cwiseAbs().maxCoeff(), 1e-15);
  EXPECT_EQ(sim.last_counts().edges, g.num_edges());
  EXPECT_GT(sim.last_counts().nodes, n);      // some surface particles are near the fluid
  EXPECT_LT(sim.last_counts().nodes, n + m / 2);  // and most are not
}

// step_vjp against finite differences of step(), as a function of [history (flattened); theta].
// container_hi_x < 1 moves the container's x = hi wall into the particle cloud (x in [0.4, 0.6]),
// so that the projection clamps some particles to it.
void expect_step_vjp_matches_fd(FeatureMode mode, bool project, double container_hi_x = 1.0, bool taper = false,
                                bool envelope = false, bool relative = false, double theta_step = 1e-5,
                                bool pairwise = false, bool contact = false, bool head = false,
                                ContactStep step = ContactStep::kFree, double stencil = 0.0) {
  SCOPED_TRACE(fmt::format("{}, projection {}, container x <= {}, taper {}, envelope {}, relative velocities {}, pairwise {}, "
                           "contact normals {}, contact head {}, contact step {}, stencil {}",
                           to_string(mode), project, container_hi_x, taper, envelope, relative, pairwise, contact, head,
                           to_string(step), stencil));
  ModelConfig config = small_config(mode);
  config.features.container_hi.x() = container_hi_x;
  config.features.sdf_gradient_taper = taper;
  config.features.sdf_gradient_stencil = stencil;
  config.features.relative_velocities = relative;
  config.features.nearness_feature = pairwise;
  config.features.contact_normals = contact;
  config.features.contact_head = head;
  config.features.nearness_onset = contact || head ? 0.5 : 0.0;
  config.gnn.node_in = FeatureBuilder(config.features).node_dim();
  config.gnn.edge_in = FeatureBuilder(config.features).edge_dim();
  config.gnn.edge_envelope = envelope;
  config.gnn.pairwise_decoder = pairwise;
  config.gnn.contact_step = step;
  Model<double> model(config);
  model.init(4);
  const sdf::SdfPtr surface = sphere();
  const int frames = model.config().features.num_velocities + 1;
  const Eigen::Index n = 60;
  const auto h0 = random_history(n, frames, 5);
  Positions particles;
  if (mode == FeatureMode::kGnsBaseline) {
    particles = random_history(40, 1, 6)[0];
    particles.col(2).array() -= 0.1;
  }
  Simulator<double> sim(model, surface.get(), mode == FeatureMode::kGnsBaseline ? &particles : nullptr,
                        {.project = project});
  const std::vector<int> which = {surface->param_index("radius"), surface->param_index("transform.translate_z"),
                                  surface->param_index("transform.angle")};
  const Eigen::Index hn = frames * n * 3;
  Eigen::VectorXd x0(hn + 3);
  for (int k = 0; k < frames; ++k) x0.segment(k * n * 3, n * 3) = Eigen::Map<const Eigen::VectorXd>(h0[static_cast<std::size_t>(k)].data(), n * 3);
  x0.tail(3) = surface->param_values()(which);

  const auto unpack = [&](const Eigen::VectorXd& x) {
    std::vector<Positions> h(static_cast<std::size_t>(frames), Positions(n, 3));
    for (int k = 0; k < frames; ++k) Eigen::Map<Eigen::VectorXd>(h[static_cast<std::size_t>(k)].data(), n * 3) = x.segment(k * n * 3, n * 3);
    Eigen::VectorXd theta = surface->param_values();
    theta(which) = x.tail(3);
    surface->set_params(theta);
    return h;
  };
  const ad::GradcheckFunction f = [&](const Eigen::VectorXd& x) {
    const auto h = unpack(x);
    Positions next;
    sim.step(h, next);
    return Eigen::VectorXd(Eigen::Map<const Eigen::VectorXd>(next.data(), n * 3));
  };
  const ad::GradcheckVjp vjp = [&](const Eigen::VectorXd& x, const Eigen::VectorXd& w) {
    const auto h = unpack(x);
    std::vector<Positions> dh(static_cast<std::size_t>(frames), Positions::Zero(n, 3));
    Eigen::VectorXd dtheta = Eigen::VectorXd::Zero(3);
    Positions dnext(n, 3);
    Eigen::Map<Eigen::VectorXd>(dnext.data(), n * 3) = w;
    sim.step_vjp(h, dnext, dh, &dtheta, which);
    Eigen::VectorXd g(hn + 3);
    for (int k = 0; k < frames; ++k) g.segment(k * n * 3, n * 3) = Eigen::Map<const Eigen::VectorXd>(dh[static_cast<std::size_t>(k)].data(), n * 3);
    g.tail(3) = dtheta;
    return g;
  };
  ad::GradcheckOptions options;
  // Positions move 1e-8 m: no edge crosses R and few ReLUs change sign (the error of the stencil
  // grows linearly with the step from the kinks it straddles: 2e-5 at 1e-7), while rounding stays
  // near 1e-6. Hence the tolerance of 1e-5 rather than ad/'s 1e-6.
  options.rel_step = 1e-8;
  options.max_full_entries = 0;
  options.num_directions = 12;
  ad::test::expect_vjp_matches_fd(f, vjp, x0, options, 1e-5);
  unpack(x0);

  // The theta part on its own (its scale is far below the positions').
  const ad::GradcheckFunction f_theta = [&](const Eigen::VectorXd& t) {
    Eigen::VectorXd x = x0;
    x.tail(3) = t;
    return f(x);
  };
  const ad::GradcheckVjp vjp_theta = [&](const Eigen::VectorXd& t, const Eigen::VectorXd& w) {
    Eigen::VectorXd x = x0;
    x.tail(3) = t;
    return Eigen::VectorXd(vjp(x, w).tail(3));
  };
  options.max_full_entries = 1 << 14;
  options.rel_step = theta_step;  // theta moves few particles' features: a wider step is safe and beats rounding
  ad::test::expect_vjp_matches_fd(f_theta, vjp_theta, x0.tail(3), options, 1e-5);
  unpack(x0);
}

TEST(Simulator, StepVjpMatchesFiniteDifferences) { expect_step_vjp_matches_fd(FeatureMode::kSurfsup, false); }
TEST(Simulator, StepVjpWithProjectionMatchesFiniteDifferences) {
  expect_step_vjp_matches_fd(FeatureMode::kSurfsup, true);
}
TEST(Simulator, StepVjpWithProjectionOntoTheContainerMatchesFiniteDifferences) {
  expect_step_vjp_matches_fd(FeatureMode::kSurfsup, true, 0.57);
}
TEST(Simulator, StepVjpWithTheGradientTaperMatchesFiniteDifferences) {
  expect_step_vjp_matches_fd(FeatureMode::kSurfsup, true, 1.0, true);
}

// grad F as the central difference of F (model/sdf_features.h): positions and theta reach the step
// through F at the 7 stencil points of each particle.
TEST(Simulator, StepVjpWithTheGradientStencilMatchesFiniteDifferences) {
  expect_step_vjp_matches_fd(FeatureMode::kSurfsup, true, 1.0, true, true, false, 1e-5, false, false, false,
                             ContactStep::kFree, 0.005);
}

TEST(Simulator, StepVjpWithTheEnvelopeMatchesFiniteDifferences) {
  expect_step_vjp_matches_fd(FeatureMode::kSurfsup, true, 1.0, true, true);
  expect_step_vjp_matches_fd(FeatureMode::kGnsBaseline, false, 1.0, false, true);
}

// A particle pair whose distance crosses R, everything else far away: with the envelope the step
// is continuous there (the jump across R is as small as the move) and the adjoint at R agrees with
// central differences whose stencil straddles R; without it the edge's message jumps in.
TEST(Simulator, EnvelopedStepIsSmoothWhereAnEdgeCrossesR) {
  for (const bool envelope : {true, false}) {
    SCOPED_TRACE(envelope ? "envelope" : "plain sums");
    ModelConfig config = small_config();
    config.features.sdf_gradient_taper = true;
    config.gnn.edge_envelope = envelope;
    Model<double> model(config);
    model.init(3);
    const double R = config.features.radius;
    const int frames = config.features.num_velocities + 1;
    // Particle 0 at rest at (0.5, 0.5, 0.8); particle 1 approaching it along x, its current
    // distance R + s (s the argument), 1 mm per frame.
    const auto history = [&](double s) {
      std::vector<Positions> h(static_cast<std::size_t>(frames), Positions(2, 3));
      for (int k = 0; k < frames; ++k) {
        h[static_cast<std::size_t>(k)].row(0) << 0.5, 0.5, 0.8;
        h[static_cast<std::size_t>(k)].row(1) << 0.5 + R + s + 1e-3 * (frames - 1 - k), 0.5, 0.8;
      }
      return h;
    };
    Simulator<double> sim(model, nullptr);
    Positions inside, outside;
    sim.step(history(-1e-9), inside);
    sim.step(history(1e-9), outside);
    const double jump = (inside - outside).cwiseAbs().maxCoeff();
    if (!envelope) {
      EXPECT_GT(jump, 1e-7);
      continue;
    }
    EXPECT_LT(jump, 1e-8);  // particle 1 itself moved by 2e-9 between the two steps
    // d(step)/ds at s = 0 by central differences over [-h, h] against the adjoint (all frames of
    // particle 1 move with s).
    const double h = 1e-6;
    Positions plus, minus;
    sim.step(history(h), plus);
    sim.step(history(-h), minus);
    const Positions fd = (plus - minus) / (2 * h);
    const auto h0 = history(0.0);
    for (int row = 0; row < 2; ++row)
      for (int col = 0; col < 3; ++col) {
        std::vector<Positions> dh(static_cast<std::size_t>(frames), Positions::Zero(2, 3));
        Positions dnext = Positions::Zero(2, 3);
        dnext(row, col) = 1.0;
        sim.step_vjp(h0, dnext, dh, nullptr, {});
        double ds = 0.0;
        for (const Positions& d : dh) ds += d(1, 0);
        EXPECT_NEAR(ds, fd(row, col), 1e-6 * (1.0 + std::abs(fd(row, col)))) << row << ", " << col;
      }
  }
}

// With sdf_gradient_taper a particle beyond R of the surface sees the constant SDF features
// (1, 0, 0, 0): its step is the same with any surface, or none. Without the taper a far surface's
// direction reaches it (which is why the taper exists).
// So does the contact head's model, whose slots carry the far surface's normal (never read).
TEST(Simulator, TaperedModelIgnoresASurfaceBeyondR) {
  for (const int variant : {0, 1, 2}) {
    const bool taper = variant != 1;
    SCOPED_TRACE(variant == 2 ? "contact head" : taper ? "taper" : "no taper");
    ModelConfig config = small_config();
    config.features.sdf_gradient_taper = taper;
    if (variant == 2) {
      config.features.relative_velocities = config.features.nearness_feature = config.features.contact_head = true;
      config.gnn.pairwise_decoder = true;
      config.gnn.node_in = FeatureBuilder(config.features).node_dim();
      config.gnn.edge_in = FeatureBuilder(config.features).edge_dim();
    }
    Model<double> model(config);
    model.init(7);
    auto h = random_history(8, config.features.num_velocities + 1, 11);
    for (auto& p : h) p.col(2).array() += 0.4;  // z in [0.63, 0.83]: F >= 0.2 m > R for the sphere
    const sdf::SdfPtr below = sphere();
    const sdf::SdfPtr beside = std::make_shared<sdf::Transform>(std::make_shared<sdf::Sphere>(0.1),
                                                                Eigen::Vector3d(0.1, 0.5, 0.7), Eigen::Vector3d(0, 0, 1), 0.0, 1.0);
    Eigen::VectorXd F;
    Positions grad;
    below->values_and_gradients(h.back(), F, grad);
    ASSERT_GT(F.minCoeff(), config.features.radius);
    beside->values_and_gradients(h.back(), F, grad);
    ASSERT_GT(F.minCoeff(), config.features.radius);
    Positions a, b, c;
    Simulator<double>(model, below.get()).step(h, a);
    Simulator<double>(model, beside.get()).step(h, b);
    Simulator<double>(model, nullptr).step(h, c);
    if (taper) {
      EXPECT_EQ(a, b);
      EXPECT_EQ(a, c);
    } else {
      EXPECT_GT((a - b).norm(), 1e-9);
      EXPECT_GT((a - c).norm(), 1e-9);
    }
  }
}

TEST(Simulator, StepVjpWithRelativeVelocitiesMatchesFiniteDifferences) {
  // The theta stencil is narrower than the others': at the default 1e-5 (F moves 1.5e-6 m) some
  // particle's nearness weight has the corner of its second derivative (F = 0 or R) inside it
  // (0.8 % error at 1e-5; within the 1e-5 tolerance at 3e-6 and below).
  expect_step_vjp_matches_fd(FeatureMode::kSurfsup, true, 0.57, true, true, true, 2e-6);
  expect_step_vjp_matches_fd(FeatureMode::kGnsBaseline, false, 0.57, false, true, true, 2e-6);
  expect_step_vjp_matches_fd(FeatureMode::kGnsBaseline, false, 0.57, false, true, true);
}

// A model in the unit container with the gradient taper, its weights from Model::init(9) with
// random perturbations (biases too: with init's zero biases the first ReLUs sit at their kink),
// and a 30-particle history at z in [0.53, 0.73]: farther than R from the sphere below and every wall.
struct FarBlock {
  explicit FarBlock(ModelConfig config) : config(std::move(config)) {
    this->config.features.sdf_gradient_taper = true;
    this->config.features.container_lo = Eigen::Vector3d::Zero();
    this->config.features.container_hi = Eigen::Vector3d::Ones();
    this->config.gnn.node_in = FeatureBuilder(this->config.features).node_dim();
    this->config.gnn.edge_in = FeatureBuilder(this->config.features).edge_dim();
    model.emplace(this->config);
    model->init(9);
    std::mt19937_64 rng(3);
    std::normal_distribution<double> nd(0.0, 0.3);
    for (Eigen::Index i = 0; i < model->params().size(); ++i) model->params().values()[i] += 0.05 * nd(rng);
    history = random_history(30, this->config.features.num_velocities + 1, 12);
    for (auto& p : history) p.col(2).array() += 0.3;
  }
  ModelConfig config;
  std::optional<Model<double>> model;
  std::vector<Positions> history;
  sdf::SdfPtr below = sphere();
};

// With relative_velocities a block farther than R from every solid and wall falls the same at any
// speed: adding a uniform velocity to its history changes its predicted acceleration by rounding
// only. Without it the velocity is a node feature and the fall depends on it (the cause measured
// by surfsup free-fall: 0.19 g per m/s on surfsup-v2-markov).
TEST(Simulator, RelativeVelocityModelFallsTheSameAtEverySpeed) {
  for (const bool relative : {true, false}) {
    SCOPED_TRACE(relative ? "relative velocities" : "absolute velocities");
    ModelConfig c = small_config();
    c.features.relative_velocities = relative;
    const FarBlock b(c);
    const ModelConfig& config = b.config;
    const auto& h = b.history;
    Eigen::VectorXd F;
    Positions grad;
    b.below->values_and_gradients(h.back(), F, grad);
    ASSERT_GT(F.minCoeff(), config.features.radius);
    Simulator<double> sim(*b.model, b.below.get(), nullptr, {.project = false});
    const auto accel = [&](const std::vector<Positions>& hist) {
      Positions next;
      sim.step(hist, next);
      return Positions(next - 2 * hist.back() + hist[hist.size() - 2]);
    };
    const Positions a0 = accel(h);
    double largest = 0;
    for (const Eigen::RowVector3d& dv_per_s : {Eigen::RowVector3d(0, 0, -2), Eigen::RowVector3d(1, 0.5, 0)}) {
      std::vector<Positions> moved = h;
      const Eigen::RowVector3d dv = dv_per_s * config.dt;
      for (std::size_t k = 0; k + 1 < moved.size(); ++k) moved[k].rowwise() -= static_cast<double>(moved.size() - 1 - k) * dv;
      largest = std::max(largest, (accel(moved) - a0).cwiseAbs().maxCoeff());
    }
    const double scale = a0.cwiseAbs().maxCoeff();
    ASSERT_GT(scale, 1e-6);
    if (relative) EXPECT_LT(largest, 1e-12 * 1e3 * scale);
    else EXPECT_GT(largest, 1e-3 * scale);
  }
}

TEST(Simulator, StepVjpWithThePairwiseDecoderMatchesFiniteDifferences) {
  expect_step_vjp_matches_fd(FeatureMode::kSurfsup, true, 0.57, true, true, true, 2e-6, true);
  expect_step_vjp_matches_fd(FeatureMode::kGnsBaseline, false, 0.57, false, true, true, 2e-6, true);
}

// The contact gate (with a nearness onset of R / 2): positions, the surface's parameters (through
// grad F and H u) and the history, against central differences.
TEST(Simulator, StepVjpWithContactNormalsMatchesFiniteDifferences) {
  expect_step_vjp_matches_fd(FeatureMode::kSurfsup, true, 0.57, true, true, true, 2e-6, true, true);
  expect_step_vjp_matches_fd(FeatureMode::kGnsBaseline, false, 0.57, false, true, true, 2e-6, true, true);
}

// The contact head (onset R / 2): positions (t through the walls and F, v_n through the last two
// frames), the surface's parameters (through F, grad F and H u), against central differences.
TEST(Simulator, StepVjpWithTheContactHeadMatchesFiniteDifferences) {
  expect_step_vjp_matches_fd(FeatureMode::kSurfsup, true, 0.57, true, true, true, 2e-6, true, false, true);
  expect_step_vjp_matches_fd(FeatureMode::kGnsBaseline, false, 0.57, false, true, true, 2e-6, true, false, true);
}

TEST(Simulator, StepVjpWithInelasticContactsMatchesFiniteDifferences) {
  expect_step_vjp_matches_fd(FeatureMode::kSurfsup, true, 0.57, true, true, true, 2e-6, true, false, true, ContactStep::kInelastic);
  expect_step_vjp_matches_fd(FeatureMode::kGnsBaseline, false, 0.57, false, true, true, 2e-6, true, false, true,
                             ContactStep::kInelastic);
}

TEST(Simulator, StepVjpWithPassiveContactsMatchesFiniteDifferences) {
  expect_step_vjp_matches_fd(FeatureMode::kSurfsup, true, 0.57, true, true, true, 2e-6, true, false, true, ContactStep::kPassive);
  expect_step_vjp_matches_fd(FeatureMode::kGnsBaseline, false, 0.57, false, true, true, 2e-6, true, false, true,
                             ContactStep::kPassive);
}

// A lone particle flying at a wall or the sphere at 1-20 m/s, under weights made large at random.
// The inelastic step: it leaves with a normal speed between its free step's and 0, the contact
// cancels some or all of the approach and never bounces it back. The passive step: it may bounce,
// but never faster than it came (|u'| <= max(|w|, |u_free|) + 3 |g| dt^2 / 2). The free head,
// with the same weights, bounces some of them faster than they came (the learned free head did:
// 13 -> 17 m/s off the floor, funnels test 00013). The passive step with restitution 0 does not
// bounce it at all: it leaves with at most 3 |g| dt^2 / 2 per contact of outward normal speed.
TEST(Simulator, InelasticAndPassiveContactsNeverBounceALoneParticleFasterThanItCame) {
  const std::pair<ContactStep, double> cases[] = {
      {ContactStep::kInelastic, 1.0}, {ContactStep::kPassive, 1.0}, {ContactStep::kPassive, 0.0}, {ContactStep::kFree, 1.0}};
  for (const auto& [step, restitution] : cases) {
    SCOPED_TRACE(std::string(to_string(step)) + " restitution " + std::to_string(restitution));
    ModelConfig c = small_config();
    c.features.relative_velocities = true;
    c.features.nearness_feature = true;
    c.features.contact_head = true;
    c.gnn.pairwise_decoder = true;
    c.gnn.contact_step = step;
    c.gnn.contact_restitution = restitution;
    c.gravity = Eigen::Vector3d(0.0, 0.0, -9.81);
    c.features.container_lo = Eigen::Vector3d::Zero();
    c.features.container_hi = Eigen::Vector3d::Ones();
    c.gnn.node_in = FeatureBuilder(c.features).node_dim();
    c.gnn.edge_in = FeatureBuilder(c.features).edge_dim();
    const sdf::SdfPtr surface = sphere();
    const Eigen::Vector3d n_sphere = (Eigen::Vector3d(0.5, 0.52, 0.38) - Eigen::Vector3d(0.5, 0.5, 0.2)).normalized();
    struct Probe {
      Eigen::RowVector3d x;
      Eigen::Vector3d n;  // into the fluid
    };
    const std::vector<Probe> probes = {{{0.5, 0.5, 0.02}, Eigen::Vector3d::UnitZ()},
                                       {{0.5, 0.5, 0.98}, -Eigen::Vector3d::UnitZ()},
                                       {{0.02, 0.5, 0.7}, Eigen::Vector3d::UnitX()},
                                       {{0.5, 0.52, 0.38}, n_sphere}};
    int bounced = 0, pushed = 0, faster = 0;
    for (const std::uint64_t seed : {1, 2, 3}) {
      Model<double> model(c);
      model.init(seed);
      std::mt19937_64 rng(seed);
      std::normal_distribution<double> nd(0.0, 1.0);
      for (Eigen::Index i = 0; i < model.params().size(); ++i) model.params().values()[i] += 2.0 * nd(rng);
      Simulator<double> sim(model, surface.get(), nullptr, {.project = false});
      for (const Probe& pr : probes) {
        for (const double speed : {1.0, 5.0, 20.0}) {
          const Eigen::RowVector3d v = -speed * c.dt * pr.n.transpose();  // m per frame, towards the solid
          std::vector<Positions> h(static_cast<std::size_t>(c.features.num_velocities + 1), Positions(1, 3));
          for (std::size_t k = 0; k < h.size(); ++k)
            for (int a = 0; a < 3; ++a) h[k](0, a) = pr.x[a] - static_cast<double>(h.size() - 1 - k) * v[a];
          Positions next;
          sim.step(h, next);
          const double u_free = (v + (c.gravity * c.dt * c.dt).transpose()).dot(pr.n.transpose());
          const double u_after = (next - h.back()).row(0).dot(pr.n.transpose());
          // Each contact within R (the floor probe is within R of the sphere too) may add 3 delta / 2.
          Eigen::VectorXd F;
          surface->values(h.back(), F);
          int contacts = F[0] < c.features.radius ? 1 : 0;
          for (int a = 0; a < 3; ++a)
            contacts += (pr.x[a] - c.features.container_lo[a] < c.features.radius) +
                        (c.features.container_hi[a] - pr.x[a] < c.features.radius);
          const double w = v.dot(pr.n.transpose()), g_frame = c.gravity.norm() * c.dt * c.dt;
          const double limit = std::max(std::abs(w), std::abs(u_free)) + 1.5 * g_frame * contacts;
          if (u_after > 1e-12) ++bounced;
          if (u_after > u_free + 1e-12) ++pushed;
          if (std::abs(u_after) > limit + 1e-12) ++faster;
          if (step == ContactStep::kPassive) {
            EXPECT_LE(std::abs(u_after), limit + 1e-12) << "seed " << seed << ", speed " << speed << ", at " << pr.x;
            if (restitution == 0.0) {
              EXPECT_LE(u_after, 1.5 * g_frame * contacts + 1e-12) << "seed " << seed << ", speed " << speed << ", at " << pr.x;
            }
          }
          if (step == ContactStep::kInelastic) {
            EXPECT_LE(u_after, 1e-12) << "seed " << seed << ", speed " << speed << ", at " << pr.x;
            EXPECT_GE(u_after, u_free - 1e-12) << "seed " << seed << ", speed " << speed << ", at " << pr.x;
          }
        }
      }
    }
    EXPECT_GT(pushed, 0);  // the contacts act
    if (step != ContactStep::kInelastic && restitution == 1.0) {
      EXPECT_GT(bounced, 0);
    }
    if (step == ContactStep::kFree) {
      EXPECT_GT(faster, 0);
    }
  }
}

// contact_normals: a lone particle (its pair terms cancel) gets from its own decoded term only a
// force along the normals of the walls and the solid within R: none along a wall, none up a
// vertical corner's edge, none tangential to the sphere. The scalar gate (the session-18 model)
// has all three, as the learned surfsup-v2-pairwise does in the drops test set, where a particle
// pressed into a vertical corner was launched upward at 77-110 g (results/models/README.md).
// The contact head has the same property by construction (a sum of t s n over the contacts).
TEST(Simulator, ContactNormalsKeepALoneParticlesOwnForceAlongTheNormals) {
  for (const int variant : {0, 1, 2}) {
    const bool contact = variant > 0;
    SCOPED_TRACE(variant == 2 ? "contact head" : variant == 1 ? "contact normals" : "scalar gate");
    ModelConfig c = small_config();
    c.features.relative_velocities = true;
    c.features.nearness_feature = true;
    c.features.contact_normals = variant == 1;
    c.features.contact_head = variant == 2;
    c.gnn.pairwise_decoder = true;
    c.gravity = Eigen::Vector3d(0.0, 0.0, -9.81);
    const FarBlock b(c);
    const sdf::SdfPtr surface = sphere();
    Simulator<double> sim(*b.model, surface.get(), nullptr, {.project = false});
    const double dt2 = b.config.dt * b.config.dt;
    // Position, velocity (m per frame) and the directions the force must not have.
    struct Probe {
      Eigen::RowVector3d x, v;
      std::vector<Eigen::Vector3d> tangents;
    };
    const Eigen::Vector3d n_sphere = (Eigen::Vector3d(0.5, 0.52, 0.38) - Eigen::Vector3d(0.5, 0.5, 0.2)).normalized();
    const Eigen::Vector3d ex = Eigen::Vector3d::UnitX();  // Eigen/Geometry is not included here: the tangent by hand
    const Eigen::Vector3d t_sphere = Eigen::Vector3d(0, -n_sphere.z(), n_sphere.y());  // n x e_x
    const std::vector<Probe> probes = {
        {{0.02, 0.5, 0.7}, {-3e-3, 1e-3, 2e-3}, {Eigen::Vector3d::UnitY(), Eigen::Vector3d::UnitZ()}},
        {{0.02, 0.98, 0.7}, {-3e-3, 2e-3, -1e-3}, {Eigen::Vector3d::UnitZ()}},
        {{0.5, 0.52, 0.38}, {1e-3, -1e-3, -3e-3}, {ex, t_sphere}}};
    double largest_tangential = 0, largest = 0;
    for (const Probe& pr : probes) {
      std::vector<Positions> h(static_cast<std::size_t>(b.config.features.num_velocities + 1), Positions(1, 3));
      for (std::size_t k = 0; k < h.size(); ++k) h[k] = pr.x - static_cast<double>(h.size() - 1 - k) * pr.v;
      Positions next;
      sim.step(h, next);
      const Eigen::Vector3d a = (next - 2 * h.back() + h[h.size() - 2]).row(0).transpose() / dt2 - b.config.gravity;
      largest = std::max(largest, a.norm());
      for (const Eigen::Vector3d& t : pr.tangents) largest_tangential = std::max(largest_tangential, std::abs(a.dot(t)));
    }
    ASSERT_GT(largest, 1e-2);  // the decoded terms act
    if (contact) EXPECT_LT(largest_tangential, 1e-9 * largest);
    else EXPECT_GT(largest_tangential, 1e-3 * largest);
  }
}

// With the pairwise decoder a block farther than R from every solid and wall has the centre-of-mass
// acceleration g dt^2 whatever the weights (its pair forces cancel, its nodes' own terms are gated
// off); without it the centre falls as the weights say (the learned models: 0.34-0.81 g, and the
// more neighbours a particle has the slower it falls, surfsup free-fall and results/models/README.md).
// With the contact head such a block has no contact at all (the head runs on zero rows).
TEST(Simulator, PairwiseModelsCentreOfMassFallsAtGravity) {
  for (const int variant : {0, 1, 2}) {
    const bool pairwise = variant > 0;
    SCOPED_TRACE(variant == 2 ? "contact head" : pairwise ? "pairwise decoder" : "node decoder");
    ModelConfig c = small_config();
    c.features.relative_velocities = true;
    c.features.nearness_feature = pairwise;
    c.features.contact_head = variant == 2;
    c.gnn.pairwise_decoder = pairwise;
    c.gravity = Eigen::Vector3d(0.5, 0.0, -9.81);
    const FarBlock b(c);
    const ModelConfig& config = b.config;
    const auto& h = b.history;
    Simulator<double> sim(*b.model, b.below.get(), nullptr, {.project = false});
    Positions next;
    sim.step(h, next);
    const Positions a = next - 2 * h.back() + h[h.size() - 2];
    const Eigen::RowVector3d g = (config.gravity * config.dt * config.dt).transpose();
    const double off = (a.colwise().mean() - g).cwiseAbs().maxCoeff();
    const double spread = (a.rowwise() - a.colwise().mean()).cwiseAbs().maxCoeff();
    ASSERT_GT(spread, 1e-3 * g.norm());  // the particles' own accelerations differ
    if (pairwise) EXPECT_LT(off, 1e-12 * g.norm());
    else EXPECT_GT(off, 1e-3 * g.norm());
  }
}

TEST(Simulator, BaselineStepVjpMatchesFiniteDifferences) {
  expect_step_vjp_matches_fd(FeatureMode::kGnsBaseline, true);
}

}  // namespace
}  // namespace surfsup::model
