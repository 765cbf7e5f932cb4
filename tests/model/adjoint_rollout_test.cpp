// Adjoint rollout (model/adjoint_rollout.h): gradients of a trajectory objective through 50 learned
// steps against central finite differences (double), float against double, segment checkpointing
// and thread-count independence.
#include "model/adjoint_rollout.h"

#include <gtest/gtest.h>
#include <omp.h>

#include <cmath>
#include <memory>
#include <numeric>
#include <random>

#include "core/error.h"
#include "model/rollout.h"
#include "model/simulator.h"
#include "sdf/deep_sdf_fit.h"
#include "sdf/deep_sdf_shape.h"
#include "sdf/marching_cubes.h"
#include "sdf/primitives.h"
#include "sdf/transform.h"

namespace surfsup::model {
namespace {

constexpr int kSteps = 50;
// Central differences over +-1e-8: the rollout is piecewise smooth (ReLUs, edges entering the graph
// at |d| = R, the projection's min), so a wider stencil straddles kinks (at 1e-7 the errors reach
// 1e-4) and a narrower one meets rounding (J is a sum of 50 steps of float-sized noise).
constexpr double kFdStep = 1e-8;

ModelConfig test_config(int latent = 16, int blocks = 2) {
  ModelConfig c;
  c.features.radius = 0.045;
  c.features.vel_std = Eigen::Vector3d::Constant(5e-3);
  c.features.vel_mean = Eigen::Vector3d(0, 0, -2e-3);
  c.acc_std = Eigen::Vector3d::Constant(1e-4);
  c.acc_mean = Eigen::Vector3d(0, 0, -9.81 * c.dt * c.dt);
  c.gnn = GnnConfig::small(FeatureBuilder(c.features).node_dim());
  c.gnn.latent = latent;
  c.gnn.message_passing = blocks;
  return c;
}

Model<double> test_model(std::uint64_t seed = 3) {
  Model<double> m(test_config());
  m.init(seed);
  return m;
}

// 300 particles (a 5 x 6 x 10 lattice of spacing 0.03 m, jittered) above the surface, falling.
struct Drop {
  Positions x0, v0;
};
Drop drop_scene(double z_bottom = 0.45, std::uint64_t seed = 11) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> jitter(-0.003, 0.003);
  Drop d;
  d.x0.resize(300, 3);
  Eigen::Index i = 0;
  for (int a = 0; a < 5; ++a)
    for (int b = 0; b < 6; ++b)
      for (int c = 0; c < 10; ++c, ++i)
        d.x0.row(i) << 0.44 + 0.03 * a + jitter(rng), 0.42 + 0.03 * b + jitter(rng), z_bottom + 0.03 * c + jitter(rng);
  d.v0 = Positions::Zero(300, 3);
  d.v0.col(2).setConstant(-2e-3);
  for (i = 0; i < 300; ++i) d.v0.row(i) += 2e-4 * Eigen::RowVector3d(jitter(rng), jitter(rng), jitter(rng)) / 0.003;
  return d;
}

// J = sum over frames f in {0, 20, 35, 50} of w_f / N sum_i |x_i - c|^2 + a smooth nonlinearity,
// so every kind of frame (initial, intermediate, final) enters.
TrajectoryObjective test_objective(int steps = kSteps) {
  TrajectoryObjective o;
  o.frames = {0, steps * 2 / 5, steps * 7 / 10, steps};
  o.evaluate = [](std::span<const Positions> x, std::span<Positions> dJ_dx) {
    const Eigen::RowVector3d c(0.55, 0.45, 0.2);
    const double w[] = {0.3, 1.0, -0.5, 2.0};
    double J = 0;
    for (std::size_t f = 0; f < x.size(); ++f) {
      const double n = static_cast<double>(x[f].rows());
      for (Eigen::Index i = 0; i < x[f].rows(); ++i) {
        const Eigen::RowVector3d d = x[f].row(i) - c;
        J += w[f] / n * (d.squaredNorm() + std::sin(5 * x[f](i, 0)));
        dJ_dx[f].row(i) = w[f] / n * 2 * d;
        dJ_dx[f](i, 0) += w[f] / n * 5 * std::cos(5 * x[f](i, 0));
      }
    }
    return J;
  };
  return o;
}

template <class T>
double objective_of_rollout(const Model<T>& model, const sdf::Sdf& surface, const Positions& x0, const Positions& v0,
                            const RolloutOptions& options) {
  const auto history = history_from_velocity(x0, v0, model.config().features.num_velocities);
  const RolloutResult r = rollout(model, &surface, history, kSteps, options);
  EXPECT_TRUE(r.status.ok()) << r.status.describe();
  const TrajectoryObjective o = test_objective();
  std::vector<Positions> x, g;
  for (const int f : o.frames) {
    x.push_back(r.frames.at(static_cast<std::size_t>(f)));
    g.push_back(Positions::Zero(x0.rows(), 3));
  }
  return o.evaluate(x, g);
}

AdjointOptions projected(int k = 1) {
  AdjointOptions o;
  o.rollout.simulator.project = true;
  o.checkpoint_every = k;
  return o;
}

sdf::SdfPtr sphere() {
  return std::make_shared<sdf::Transform>(std::make_shared<sdf::Sphere>(0.12), Eigen::Vector3d(0.5, 0.5, 0.28),
                                          Eigen::Vector3d::UnitZ(), 0.0, 1.0);
}
sdf::SdfPtr tilted_box() {
  return std::make_shared<sdf::Transform>(std::make_shared<sdf::Box>(Eigen::Vector3d(0.1, 0.25, 0.08)),
                                          Eigen::Vector3d(0.5, 0.48, 0.3), Eigen::Vector3d(0.3, 0.2, 1.0), 0.4, 1.0);
}
sdf::SdfPtr funnel() {
  return std::make_shared<sdf::Transform>(std::make_shared<sdf::Funnel>(0.085, 0.12, 0.06, 0.025),
                                          Eigen::Vector3d(0.5, 0.5, 0.45), Eigen::Vector3d::UnitZ(), 0.0, 1.0);
}

struct FdCase {
  std::string name;
  sdf::SdfPtr surface;
  std::vector<std::string> params;
  double z_bottom = 0.45;  // of the particle block
  double fd_step = kFdStep;
};

// dJ/dtheta of each named parameter against the central difference (J(theta + h) - J(theta - h)) / 2h.
void expect_theta_gradient_matches_fd(const FdCase& c, double tolerance) {
  SCOPED_TRACE(c.name);
  const Model<double> model = test_model();
  const Drop d = drop_scene(c.z_bottom);
  const AdjointOptions options = projected();
  const std::vector<int> which = param_indices(*c.surface, c.params);
  const AdjointResult r =
      adjoint_rollout_from_velocity(model, c.surface.get(), which, d.x0, d.v0, kSteps, test_objective(), options);
  ASSERT_TRUE(r.completed) << r.status.describe();
  EXPECT_NEAR(r.J, objective_of_rollout(model, *c.surface, d.x0, d.v0, options.rollout), 1e-14);
  const Eigen::VectorXd theta = c.surface->param_values();
  for (std::size_t j = 0; j < which.size(); ++j) {
    const auto fd_at = [&](double h) {
      Eigen::VectorXd tp = theta, tm = theta;
      tp[which[j]] += h;
      tm[which[j]] -= h;
      c.surface->set_params(tp);
      const double jp = objective_of_rollout(model, *c.surface, d.x0, d.v0, options.rollout);
      c.surface->set_params(tm);
      const double jm = objective_of_rollout(model, *c.surface, d.x0, d.v0, options.rollout);
      c.surface->set_params(theta);
      return (jp - jm) / (2 * h);
    };
    // An exact SDF's grad F is continuous but not differentiable where a particle's nearest
    // feature changes (a face to a rim), so J is C1 with kinks in its slope. Where the difference
    // misses, and disagrees with the one at a tenth of the step, its stencil straddles such a kink
    // and the smaller step is the reference (the funnel's R: 1.0e-4 at 1e-8, 6.5e-6 at 1e-9).
    const double adj = r.dJ_dtheta[static_cast<Eigen::Index>(j)];
    const double fd_h = fd_at(c.fd_step);
    const auto rel_to = [&](double f) { return std::abs(adj - f) / std::max(std::abs(f), 1e-300); };
    bool straddles = false;
    double fd = fd_h;
    if (rel_to(fd_h) >= tolerance) {
      const double fd_tenth = fd_at(c.fd_step / 10);
      straddles = std::abs(fd_h - fd_tenth) > tolerance * std::abs(fd_tenth);
      if (straddles) fd = fd_tenth;
    }
    const double rel = rel_to(fd);
    ::testing::Test::RecordProperty(c.name + "." + c.params[j], fmt::format("{:.3e}", rel));
    fmt::print("  {}.{}: adjoint {:.10e}  fd {:.10e}  rel {:.2e}{}\n", c.name, c.params[j], adj, fd, rel,
               straddles ? "  (at a tenth of the step: the step straddles a kink)" : "");
    EXPECT_LT(rel, tolerance) << c.params[j] << ": adjoint " << adj << ", finite differences " << fd;
    EXPECT_GT(std::abs(fd), 1e-4) << c.params[j] << ": the objective hardly depends on it";
  }
}

TEST(AdjointRollout, SphereRadiusMatchesFiniteDifferences) {
  expect_theta_gradient_matches_fd({"sphere", sphere(), {"radius", "transform.translate_z"}}, 1e-5);
}

TEST(AdjointRollout, BoxSizeAndRotationMatchFiniteDifferences) {
  expect_theta_gradient_matches_fd({"box", tilted_box(), {"size_x", "size_y", "size_z", "transform.angle"}}, 1e-5);
}

TEST(AdjointRollout, FunnelMatchesFiniteDifferences) {
  expect_theta_gradient_matches_fd({"funnel", funnel(), {"R", "H", "r1", "r2"}, 0.62}, 1e-5);
}


// A member of a small DeepSDF family (issue "DeepSDF latent-code design"): dJ/dz through 50 steps
// against central differences, the code's VJP being the batched reverse pass of DeepSdfShape.
// The family learns a sphere and a box where the other cases put their solids, for 150 steps:
// enough for a solid under the falling block whose shape moves with the code.
TEST(AdjointRollout, DeepSdfCodeMatchesFiniteDifferences) {
  const Eigen::Vector3d at(0.5, 0.5, 0.28);
  const auto placed = [&](const sdf::Sdf& s) {
    io::TriangleMesh m = sdf::mesh_sdf(s, Eigen::Vector3d::Constant(-0.2), Eigen::Vector3d::Constant(0.2), 16);
    m.vertices.rowwise() += at.transpose();
    return m;
  };
  sdf::ShapeSampleSettings ss;
  ss.near = 400;
  ss.volume = 200;
  ss.surface = 10;
  std::vector<sdf::ShapeSamples> shapes = {sdf::sample_shape(placed(sdf::Sphere(0.12)), ss, "sphere", "test"),
                                           sdf::sample_shape(placed(sdf::Box(Eigen::Vector3d(0.3, 0.2, 0.16))), ss, "box", "test")};
  sdf::DeepSdfFitSettings fs;
  fs.width = 16;
  fs.depth = 2;
  fs.code_dim = 3;
  fs.first_omega = fs.hidden_omega = 4;
  fs.steps = 150;
  fs.shapes_per_batch = 2;
  fs.points_per_shape = 256;
  fs.code_init_std = 0.3;
  fs.lr_initial = 3e-3;
  fs.lr_final = 3e-4;
  sdf::DeepSdfFitter fit(shapes, fs, "test");
  for (int k = 0; k < fs.steps; ++k) fit.step();
  const auto family = std::make_shared<sdf::DeepSdfFamily>(fit.family());
  auto shape = std::make_shared<sdf::DeepSdfShape>(family, "", family->code_of("sphere"), 5.0);
  shape->set_float_kernels(false);
  // The code's entries move J less than a radius does: at +-1e-8 rounding shows (z0's differences
  // scatter by 2e-5 between steps of 3e-9 and 1e-8), from 3e-8 to 1e-7 they agree with the adjoint
  // to 2.5e-6.
  expect_theta_gradient_matches_fd({"deepsdf", shape, {"z0", "z1", "z2"}, 0.45, 3e-8}, 1e-5);
}

// <dJ/dx0, d> and <dJ/dv0, d> for random unit-scale directions d against central differences.
TEST(AdjointRollout, InitialPositionsAndVelocitiesMatchFiniteDifferences) {
  const Model<double> model = test_model();
  const Drop d = drop_scene();
  const sdf::SdfPtr surface = sphere();
  const AdjointOptions options = projected();
  const AdjointResult r = adjoint_rollout_from_velocity(model, surface.get(), {}, d.x0, d.v0, kSteps, test_objective(), options);
  ASSERT_TRUE(r.completed);
  EXPECT_EQ(r.dJ_dtheta.size(), 0);
  // Single coordinates, the largest entries of each gradient (smaller ones sit nearer FD noise): a
  // direction over all particles moves every pair at once, and some pair then crosses R within the
  // stencil. An edge entering the graph is a jump of J (about 1e-6 here), which central differences
  // turn into jump / 2h: a probe whose differences at h and h / 2 disagree straddles one and is
  // skipped (at most one of four per gradient), every other one must match.
  for (const bool velocity : {false, true}) {
    const Positions& g = velocity ? r.dJ_dvelocities : r.dJ_dpositions;
    std::vector<Eigen::Index> order(static_cast<std::size_t>(g.size()));
    std::iota(order.begin(), order.end(), 0);
    std::partial_sort(order.begin(), order.begin() + 4, order.end(),
                      [&](Eigen::Index a, Eigen::Index b) { return std::abs(g.data()[a]) > std::abs(g.data()[b]); });
    int clean = 0;
    for (int probe = 0; probe < 4; ++probe) {
      const Eigen::Index particle = order[static_cast<std::size_t>(probe)] / 3;
      const int axis = static_cast<int>(order[static_cast<std::size_t>(probe)] % 3);
      const auto fd = [&](double h) {
        const auto at = [&](double dh) {
          Positions x = d.x0, v = d.v0;
          (velocity ? v : x)(particle, axis) += dh;
          return objective_of_rollout(model, *surface, x, v, options.rollout);
        };
        return (at(h) - at(-h)) / (2 * h);
      };
      // A velocity moves its particle T times as far: a step 10 times smaller keeps it as clear of jumps.
      const double h = velocity ? kFdStep / 10 : kFdStep;
      const double fd_h = fd(h), fd_half = fd(h / 2);
      const double adj = g(particle, axis);
      const double rel = std::abs(adj - fd_h) / std::abs(fd_h);
      const bool jump = std::abs(fd_h - fd_half) > 1e-3 * std::abs(fd_h);
      fmt::print("  d{}({}, {}): adjoint {:.10e}  fd {:.10e} (h/2: {:.10e})  rel {:.2e}{}\n", velocity ? "v0" : "x0",
                 particle, axis, adj, fd_h, fd_half, rel, jump ? "  straddles a jump: skipped" : "");
      if (jump) continue;
      ++clean;
      EXPECT_LT(rel, 1e-5) << (velocity ? "velocity " : "position ") << particle << ", " << axis;
    }
    EXPECT_GE(clean, 3);
  }
}

// dJ/d(network weights) through 6 projected steps (multi-step training, model/training.h): the
// largest entries and a random direction over all weights against central differences. The edge
// envelope makes the step C1, so no edge enters the graph with a jump inside the stencil.
TEST(AdjointRollout, WeightGradientsMatchFiniteDifferences) {
  constexpr int kShort = 6;
  ModelConfig config = test_config();
  config.gnn.edge_envelope = true;
  Model<double> model(config);
  model.init(5);
  // init() zeroes the biases, so the edge encoder's first ReLUs sit at their kink on every
  // self-edge (features 0): random biases move every pre-activation off it.
  std::mt19937_64 rng(7);
  std::normal_distribution<double> normal;
  for (const auto& slice : model.params().slices()) {
    if (!slice.name.ends_with("/b")) continue;
    for (Eigen::Index j = 0; j < slice.size(); ++j) model.params().values()[slice.offset + j] = 0.1 * normal(rng);
  }
  const Drop d = drop_scene();
  const sdf::SdfPtr surface = sphere();
  AdjointOptions options = projected();
  options.weight_gradients = true;
  const AdjointResult r =
      adjoint_rollout_from_velocity(model, surface.get(), {}, d.x0, d.v0, kShort, test_objective(kShort), options);
  ASSERT_TRUE(r.completed) << r.status.describe();
  ASSERT_EQ(r.dJ_dweights.size(), model.params().size());
  const auto J_at = [&](const Eigen::VectorXd& w) {
    Model<double> m = model;
    m.params().values() = w;
    const auto history = history_from_velocity(d.x0, d.v0, m.config().features.num_velocities);
    const RolloutResult roll = rollout(m, surface.get(), history, kShort, options.rollout);
    EXPECT_TRUE(roll.status.ok());
    const TrajectoryObjective o = test_objective(kShort);
    std::vector<Positions> x, g;
    for (const int f : o.frames) {
      x.push_back(roll.frames.at(static_cast<std::size_t>(f)));
      g.push_back(Positions::Zero(d.x0.rows(), 3));
    }
    return o.evaluate(x, g);
  };
  const Eigen::VectorXd w0 = model.params().values();
  EXPECT_NEAR(J_at(w0), r.J, 1e-14);
  const double h = 1e-6;
  std::vector<Eigen::Index> order(static_cast<std::size_t>(w0.size()));
  std::iota(order.begin(), order.end(), 0);
  std::partial_sort(order.begin(), order.begin() + 4, order.end(), [&](Eigen::Index a, Eigen::Index b) {
    return std::abs(r.dJ_dweights[a]) > std::abs(r.dJ_dweights[b]);
  });
  for (int probe = 0; probe < 4; ++probe) {
    const Eigen::Index j = order[static_cast<std::size_t>(probe)];
    Eigen::VectorXd wp = w0, wm = w0;
    wp[j] += h;
    wm[j] -= h;
    const double fd = (J_at(wp) - J_at(wm)) / (2 * h);
    const double rel = std::abs(r.dJ_dweights[j] - fd) / std::abs(fd);
    fmt::print("  dJ/dw[{}]: adjoint {:.10e}  fd {:.10e}  rel {:.2e}\n", j, r.dJ_dweights[j], fd, rel);
    EXPECT_LT(rel, 1e-6) << "weight " << j;
  }
  Eigen::VectorXd dir(w0.size());
  for (Eigen::Index j = 0; j < dir.size(); ++j) dir[j] = normal(rng);
  dir /= dir.norm();
  const double fd = (J_at(w0 + h * dir) - J_at(w0 - h * dir)) / (2 * h);
  const double adj = r.dJ_dweights.dot(dir);
  fmt::print("  <dJ/dw, u>: adjoint {:.10e}  fd {:.10e}  rel {:.2e}\n", adj, fd, std::abs(adj - fd) / std::abs(fd));
  EXPECT_LT(std::abs(adj - fd), 1e-6 * std::abs(fd));
  EXPECT_GT(std::abs(fd), 1e-8);
  // Not asked for: no weight gradient.
  options.weight_gradients = false;
  EXPECT_EQ(adjoint_rollout_from_velocity(model, surface.get(), {}, d.x0, d.v0, kShort, test_objective(kShort), options)
                .dJ_dweights.size(),
            0);
}

// The same adjoint with a float network (cast weights) against double: J, dJ/dtheta, dJ/dx0.
TEST(AdjointRollout, FloatAgreesWithDouble) {
  const Model<double> model = test_model();
  const Model<float> model_f = model.cast<float>();
  const Drop d = drop_scene(0.62);
  const sdf::SdfPtr surface = funnel();
  const std::vector<int> which = param_indices(*surface, {"R", "H", "r1", "r2"});
  const AdjointResult rd = adjoint_rollout_from_velocity(model, surface.get(), which, d.x0, d.v0, kSteps, test_objective(), projected());
  const AdjointResult rf = adjoint_rollout_from_velocity(model_f, surface.get(), which, d.x0, d.v0, kSteps, test_objective(), projected());
  ASSERT_TRUE(rd.completed && rf.completed);
  const double e_theta = (rf.dJ_dtheta - rd.dJ_dtheta).norm() / rd.dJ_dtheta.norm();
  const double e_x = (rf.dJ_dpositions - rd.dJ_dpositions).norm() / rd.dJ_dpositions.norm();
  const double e_v = (rf.dJ_dvelocities - rd.dJ_dvelocities).norm() / rd.dJ_dvelocities.norm();
  fmt::print("  float vs double: J {:.2e}, dJ/dtheta {:.2e}, dJ/dx0 {:.2e}, dJ/dv0 {:.2e}\n",
             std::abs(rf.J - rd.J) / std::abs(rd.J), e_theta, e_x, e_v);
  EXPECT_LT(std::abs(rf.J - rd.J), 1e-2 * std::abs(rd.J));
  EXPECT_LT(e_theta, 1e-2);
  EXPECT_LT(e_x, 1e-2);
  EXPECT_LT(e_v, 1e-2);
  EXPECT_GT(e_theta + e_x, 0.0);  // float really ran in float
}

// Segment checkpointing recomputes the same frames, so every k gives the same gradient.
TEST(AdjointRollout, CheckpointingGivesTheSameGradient) {
  const Model<double> model = test_model();
  const Drop d = drop_scene();
  const sdf::SdfPtr surface = tilted_box();
  const std::vector<int> which = param_indices(*surface, {"size_x", "size_z", "transform.angle"});
  const AdjointResult all = adjoint_rollout_from_velocity(model, surface.get(), which, d.x0, d.v0, kSteps, test_objective(), projected(1));
  ASSERT_TRUE(all.completed);
  for (const int k : {5, 50}) {
    SCOPED_TRACE(fmt::format("k = {}", k));
    const AdjointResult r = adjoint_rollout_from_velocity(model, surface.get(), which, d.x0, d.v0, kSteps, test_objective(), projected(k));
    ASSERT_TRUE(r.completed);
    EXPECT_EQ(r.J, all.J);
    EXPECT_LE((r.dJ_dtheta - all.dJ_dtheta).cwiseAbs().maxCoeff(), 1e-12 * all.dJ_dtheta.cwiseAbs().maxCoeff());
    EXPECT_LE((r.dJ_dpositions - all.dJ_dpositions).cwiseAbs().maxCoeff(), 1e-12 * all.dJ_dpositions.cwiseAbs().maxCoeff());
    EXPECT_LE((r.dJ_dvelocities - all.dJ_dvelocities).cwiseAbs().maxCoeff(), 1e-12 * all.dJ_dvelocities.cwiseAbs().maxCoeff());
    fmt::print("  k = {}: max |d dJ/dtheta| {:.1e}, stored {:.2f} MB (k = 1: {:.2f} MB)\n", k,
               (r.dJ_dtheta - all.dJ_dtheta).cwiseAbs().maxCoeff(), r.stored_bytes / 1e6, all.stored_bytes / 1e6);
    EXPECT_LE(r.stored_bytes, all.stored_bytes);
  }
  // k > K + 1 stores less than every frame; k = 7 does not divide T.
  for (const int k : {7, 10}) {
    const AdjointResult r = adjoint_rollout_from_velocity(model, surface.get(), which, d.x0, d.v0, kSteps, test_objective(), projected(k));
    EXPECT_LE((r.dJ_dtheta - all.dJ_dtheta).cwiseAbs().maxCoeff(), 1e-12 * all.dJ_dtheta.cwiseAbs().maxCoeff());
    EXPECT_LT(r.stored_bytes, all.stored_bytes) << "k = " << k;
  }
}

// Damping weighs a path from the design at step s to objective frame f by damping^(f - s - 1),
// however many frames each of its steps spans (a step reads K + 1 frames). With J of frame 3 alone,
// dJ/dtheta = c0 + c1 d + c2 d^2 for damping d, c_k the share of the design's effect in step 2 - k
// only: each c_k against central differences with theta moved in that one step.
TEST(AdjointRollout, DampingWeighsEachPathByItsLength) {
  const Model<double> model = test_model();
  ASSERT_GE(model.config().features.num_velocities, 2);  // steps read frames 2 and more back
  const Drop d = drop_scene(0.42);  // 2 cm above the sphere's top: within R from the first step
  const sdf::SdfPtr surface = sphere();
  const std::vector<int> which = param_indices(*surface, {"radius", "transform.translate_z"});
  constexpr int kT = 3;
  const Eigen::RowVector3d c(0.55, 0.45, 0.2);
  TrajectoryObjective obj;
  obj.frames = {kT};
  obj.evaluate = [&c](std::span<const Positions> x, std::span<Positions> g) {
    const double n = static_cast<double>(x[0].rows());
    double J = 0;
    for (Eigen::Index i = 0; i < x[0].rows(); ++i) {
      const Eigen::RowVector3d r = x[0].row(i) - c;
      J += (r.squaredNorm() + std::sin(5 * x[0](i, 0))) / n;
      g[0].row(i) += 2 * r / n;
      g[0](i, 0) += 5 * std::cos(5 * x[0](i, 0)) / n;
    }
    return J;
  };
  const auto grad = [&](double damping, int k = 1) {
    AdjointOptions a = projected(k);
    a.damping = damping;
    const AdjointResult r = adjoint_rollout_from_velocity(model, surface.get(), which, d.x0, d.v0, kT, obj, a);
    EXPECT_TRUE(r.completed) << r.status.describe();
    return r;
  };
  const AdjointResult exact = grad(1.0), zero = grad(0.0), half = grad(0.5);
  EXPECT_EQ(zero.J, exact.J);
  const double scale = exact.dJ_dtheta.cwiseAbs().maxCoeff();
  const Eigen::VectorXd c0 = zero.dJ_dtheta;
  const Eigen::VectorXd c1 = 4 * half.dJ_dtheta - 3 * zero.dJ_dtheta - exact.dJ_dtheta;
  const Eigen::VectorXd c2 = 2 * exact.dJ_dtheta - 4 * half.dJ_dtheta + 2 * zero.dJ_dtheta;
  // Just below 1 the damped path gives the exact adjoint; checkpointing does not change it.
  EXPECT_LE((grad(std::nextafter(1.0, 0.0)).dJ_dtheta - exact.dJ_dtheta).cwiseAbs().maxCoeff(), 1e-12 * scale);
  EXPECT_LE((grad(0.7, 2).dJ_dtheta - grad(0.7, 1).dJ_dtheta).cwiseAbs().maxCoeff(), 1e-12 * scale);

  // x_3 with theta + delta during step `moved` only (the other steps at theta).
  const int K = model.config().features.num_velocities;
  const AdjointOptions opts = projected();
  Simulator<double> sim(model, surface.get(), nullptr, opts.rollout.simulator);
  const Eigen::VectorXd theta = surface->param_values();
  const auto final_frame = [&](int moved, int j, double delta) {
    std::vector<Positions> window = history_from_velocity(d.x0, d.v0, K);
    Positions next;
    for (int t = 0; t < kT; ++t) {
      Eigen::VectorXd th = theta;
      if (t == moved) th[which[static_cast<std::size_t>(j)]] += delta;
      surface->set_params(th);
      sim.step(window, next);
      window.erase(window.begin());
      window.push_back(next);
    }
    surface->set_params(theta);
    return next;
  };
  std::vector<Positions> x3{final_frame(-1, 0, 0.0)}, lambda{Positions::Zero(d.x0.rows(), 3)};
  obj.evaluate(x3, lambda);
  const Eigen::VectorXd* coefficient[] = {&c0, &c1, &c2};
  for (int k = 0; k < kT; ++k) {
    for (std::size_t j = 0; j < which.size(); ++j) {
      const Positions dx = final_frame(kT - 1 - k, static_cast<int>(j), kFdStep) - final_frame(kT - 1 - k, static_cast<int>(j), -kFdStep);
      const double fd = (lambda[0].array() * dx.array()).sum() / (2 * kFdStep);
      const double adj = (*coefficient[k])[static_cast<Eigen::Index>(j)];
      fmt::print("  c{} (theta moved in step {} only), parameter {}: adjoint {:.10e}  fd {:.10e}\n", k, kT - 1 - k, j, adj, fd);
      EXPECT_NEAR(adj, fd, 3e-5 * scale);
      EXPECT_GT(std::abs(fd), 1e-2 * scale) << "the test needs every step's share to matter";
    }
  }
  AdjointOptions bad = projected();
  bad.damping = 1.5;
  EXPECT_THROW(adjoint_rollout_from_velocity(model, surface.get(), which, d.x0, d.v0, kT, obj, bad), Error);
}

// Deterministic reductions and serial Eigen GEMMs: the gradient is the same bits on 1 and 2 threads.
TEST(AdjointRollout, SameGradientOnOneAndTwoThreads) {
  const Model<double> model = test_model();  // E x L = 4500 x 16: the edge tiles run on threads
  const Drop d = drop_scene();
  const sdf::SdfPtr surface = sphere();
  const std::vector<int> which = param_indices(*surface, {"radius", "transform.translate_z"});
  const int threads = omp_get_max_threads();
  const int eigen_threads = Eigen::nbThreads();
  omp_set_num_threads(1);
  const AdjointResult one = adjoint_rollout_from_velocity(model, surface.get(), which, d.x0, d.v0, 8, test_objective(8), projected(3));
  omp_set_num_threads(2);
  const AdjointResult two = adjoint_rollout_from_velocity(model, surface.get(), which, d.x0, d.v0, 8, test_objective(8), projected(3));
  EXPECT_EQ(Eigen::nbThreads(), 2);  // the serial-GEMM guard restored Eigen's default
  omp_set_num_threads(threads);
  ASSERT_TRUE(one.completed && two.completed);
  EXPECT_EQ(one.J, two.J);
  EXPECT_EQ(one.dJ_dtheta, two.dJ_dtheta);
  EXPECT_EQ(one.dJ_dpositions, two.dJ_dpositions);
  EXPECT_EQ(one.dJ_dvelocities, two.dJ_dvelocities);
  (void)eigen_threads;
}

TEST(AdjointRollout, FailedForwardReturnsItsStatusAndNoGradient) {
  const Model<double> model = test_model();
  Drop d = drop_scene();
  d.v0.col(0).setConstant(0.05);  // 10 m/s sideways: out of the container within a few steps
  const sdf::SdfPtr surface = sphere();
  // Without the projection, which would hold the particles on the container's walls.
  AdjointOptions options = projected();
  options.rollout.simulator.project = false;
  const AdjointResult r = adjoint_rollout_from_velocity(model, surface.get(), {0}, d.x0, d.v0, kSteps, test_objective(), options);
  EXPECT_FALSE(r.completed);
  EXPECT_EQ(r.status.code, RolloutStatusCode::kLeftContainer);
  EXPECT_GT(r.status.step, 0);
  EXPECT_LT(r.status.step, kSteps);
  EXPECT_TRUE(std::isnan(r.J));
  EXPECT_EQ(r.dJ_dtheta.size(), 0);
  EXPECT_EQ(r.dJ_dpositions.size(), 0);
}

TEST(AdjointRollout, InvalidInputThrows) {
  const Model<double> model = test_model();
  const Drop d = drop_scene();
  const sdf::SdfPtr surface = sphere();
  TrajectoryObjective o = test_objective();
  EXPECT_THROW(adjoint_rollout_from_velocity(model, surface.get(), {}, d.x0, d.v0, 0, o), Error);
  EXPECT_THROW(adjoint_rollout_from_velocity(model, surface.get(), {99}, d.x0, d.v0, kSteps, o), Error);
  EXPECT_THROW(adjoint_rollout_from_velocity(model, surface.get(), {0, 0}, d.x0, d.v0, kSteps, o), Error);
  EXPECT_THROW(adjoint_rollout_from_velocity(model, nullptr, {0}, d.x0, d.v0, kSteps, o), Error);
  EXPECT_THROW(adjoint_rollout_from_velocity(model, surface.get(), {}, d.x0, d.v0, kSteps, o, projected(0)), Error);
  EXPECT_THROW(param_indices(*surface, {"no_such_parameter"}), Error);
  o.frames = {0, kSteps + 1};
  EXPECT_THROW(adjoint_rollout_from_velocity(model, surface.get(), {}, d.x0, d.v0, kSteps, o), Error);
  o.frames = {3, 3};
  EXPECT_THROW(adjoint_rollout_from_velocity(model, surface.get(), {}, d.x0, d.v0, kSteps, o), Error);
}

}  // namespace
}  // namespace surfsup::model
