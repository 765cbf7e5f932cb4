// Trainer and checkpoints (model/training.h, model/checkpoint.h); Adam's own tests are in tests/ad.
#include <gtest/gtest.h>
#include <omp.h>

#include <filesystem>

#include "core/error.h"
#include "io/hdf5.h"
#include "model/checkpoint.h"
#include "model/training.h"
#include "sdf/primitives.h"

namespace surfsup::model {
namespace {

namespace fs = std::filesystem;

// A scene of n particles on a jittered lattice above a sphere, falling with a constant
// acceleration g per frame^2 plus a per-particle constant velocity (a ballistic trajectory,
// so the target acceleration is the same everywhere): frames x n x 3.
std::shared_ptr<TrainingScene> ballistic_scene(int side, int frames, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  auto s = std::make_shared<TrainingScene>();
  s->name = "ballistic " + std::to_string(seed);
  const int n = side * side * side;
  s->positions.dims = {static_cast<std::size_t>(frames), static_cast<std::size_t>(n), 3};
  s->positions.data.resize(s->positions.dims[0] * s->positions.dims[1] * 3);
  const double g = -2e-4, h = 0.04;
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d p0(0.35 + h * (i % side) + 0.005 * u(rng), 0.35 + h * ((i / side) % side) + 0.005 * u(rng),
                             0.6 + h * (i / (side * side)) + 0.005 * u(rng));
    const Eigen::Vector3d v0(1e-3 * u(rng), 1e-3 * u(rng), 0.0);
    for (int f = 0; f < frames; ++f) {
      Eigen::Vector3d p = p0 + f * v0;
      p.z() += 0.5 * g * f * f;
      for (int d = 0; d < 3; ++d)
        s->positions.data[(static_cast<std::size_t>(f) * n + i) * 3 + d] = static_cast<float>(p[d]);
    }
  }
  s->surface = std::make_shared<sdf::Sphere>(0.15);
  return s;
}

ModelConfig tiny_config() {
  ModelConfig c;
  c.features.radius = 0.09;
  c.features.container_lo = Eigen::Vector3d::Zero();
  c.features.container_hi = Eigen::Vector3d::Ones();
  const FeatureBuilder probe(c.features);
  c.gnn = GnnConfig::small(probe.node_dim());
  c.gnn.latent = 8;
  c.gnn.message_passing = 1;
  DatasetStatistics stats;
  stats.vel_std = Eigen::Vector3d::Constant(2e-3);
  stats.acc_mean = Eigen::Vector3d(0, 0, -1e-4);
  stats.acc_std = Eigen::Vector3d::Constant(1e-4);
  set_normalization(c, stats, 1e-4);
  return c;
}

TrainingSettings tiny_settings() {
  TrainingSettings s;
  s.noise_std = 1e-4;
  s.batch_size = 2;
  s.seed = 11;
  s.validation_samples = 4;
  s.adam.lr_initial = 3e-3;
  s.adam.lr_final = 1e-5;
  s.adam.decay_steps = 1000;
  return s;
}

// The loss of the frame-6 sample of `scene`, without noise, under tiny_settings() with the one
// change `adjust` makes; the trainer holds `train` (the sample's scene is passed directly).
template <class Adjust>
double weighted_loss(Model<float>& m, const std::shared_ptr<const TrainingScene>& train, const TrainingScene& scene,
                     Adjust adjust) {
  TrainingSettings s = tiny_settings();
  adjust(s);
  Trainer t(m, {train}, {}, s);
  return t.sample_loss(scene, Trainer::Sample{0, 6, {}}, nullptr, 1.0f, 0);
}

std::vector<std::shared_ptr<const TrainingScene>> scenes(int count, std::uint64_t seed0) {
  std::vector<std::shared_ptr<const TrainingScene>> out;
  for (int i = 0; i < count; ++i) out.push_back(ballistic_scene(3, 12, seed0 + static_cast<std::uint64_t>(i)));
  return out;
}

TEST(Trainer, LossFallsBelowAFifthOfItsStart) {
  omp_set_num_threads(1);
  Model<float> m(tiny_config());
  m.init(5);
  Trainer t(m, scenes(3, 1), scenes(1, 100), tiny_settings());
  const double v0 = t.validation_loss();
  for (int i = 0; i < 300; ++i) t.step();
  const double v1 = t.validation_loss();
  EXPECT_GT(v0, 0);
  EXPECT_LT(v1, 0.2 * v0) << "validation loss " << v0 << " -> " << v1;
}

TEST(Trainer, ValidationSamplesAreFixed) {
  Model<float> m(tiny_config());
  m.init(5);
  Trainer t(m, scenes(2, 1), scenes(2, 100), tiny_settings());
  EXPECT_EQ(t.validation_loss(), t.validation_loss());
}

Eigen::VectorXf train_steps(int threads, int steps) {
  omp_set_num_threads(threads);
  Model<float> m(tiny_config());
  m.init(5);
  Trainer t(m, scenes(3, 1), {}, tiny_settings());
  for (int i = 0; i < steps; ++i) t.step();
  omp_set_num_threads(1);
  return m.params().values();
}

// The trainer's state and the model saved as a training checkpoint at `file`, and read back.
Checkpoint round_trip(const Trainer& t, const Model<float>& m, const fs::path& file) {
  TrainingState st;
  t.save_state(st);
  st.recipe = "test";
  save_checkpoint(file, m, &st);
  Checkpoint c = load_checkpoint(file);
  EXPECT_TRUE(c.training.has_value());
  return c;
}

TEST(Trainer, OneAndTwoThreadsGiveTheSameParametersBitwise) {
  const Eigen::VectorXf a = train_steps(1, 6), b = train_steps(2, 6);
  ASSERT_EQ(a.size(), b.size());
  EXPECT_TRUE((a.array() == b.array()).all());
}

TEST(Trainer, ResumeFromACheckpointContinuesBitwise) {
  omp_set_num_threads(1);
  const Eigen::VectorXf straight = train_steps(1, 20);

  const fs::path file = fs::temp_directory_path() / "surfsup_training_test_resume.h5";
  Model<float> m(tiny_config());
  m.init(5);
  Trainer first(m, scenes(3, 1), {}, tiny_settings());
  for (int i = 0; i < 10; ++i) first.step();
  Checkpoint c = round_trip(first, m, file);
  ASSERT_TRUE(c.training.has_value());
  EXPECT_EQ(c.training->step, 10);
  Trainer t(c.model, scenes(3, 1), {}, tiny_settings());
  t.restore_state(*c.training);
  for (int i = 0; i < 10; ++i) t.step();
  const Eigen::VectorXf resumed = c.model.params().values();
  EXPECT_TRUE((straight.array() == resumed.array()).all());
  fs::remove(file);
}

TEST(Trainer, RejectsScenesTooShortOrWithoutSurface) {
  Model<float> m(tiny_config());
  auto short_scene = ballistic_scene(2, 6, 1);  // needs num_velocities + 2 = 7 frames
  EXPECT_THROW(Trainer(m, {short_scene}, {}, tiny_settings()), Error);
  auto bare = ballistic_scene(2, 10, 1);
  bare->surface = nullptr;
  EXPECT_THROW(Trainer(m, {bare}, {}, tiny_settings()), Error);
}

TEST(Trainer, NoiseChangesTheInputsButNotTheCleanTarget) {
  // With noise, the target acceleration corrects the noisy last velocity; with a model that
  // outputs exactly the clean normalised acceleration (zero weights but the decoder bias), the
  // noise-free loss is zero.
  ModelConfig c = tiny_config();
  Model<float> m(c);
  const Eigen::Vector3d a_norm = m.normalize_acceleration(Eigen::Vector3d(0, 0, -2e-4));
  const Eigen::Index bias = m.params().index_of("decoder/linear_" + std::to_string(c.gnn.mlp_hidden_layers) + "/b");
  for (int d = 0; d < 3; ++d) m.params().view(bias)(0, d) = static_cast<float>(a_norm[d]);
  TrainingSettings s = tiny_settings();
  Trainer t(m, scenes(1, 1), {}, s);
  const auto scene = scenes(1, 1)[0];
  Trainer::Sample clean{0, 6, {}};
  // Only the float storage of the positions separates the prediction from the target.
  EXPECT_LT(t.sample_loss(*scene, clean, nullptr, 1.0f, 0), 1e-5);
  // With noise the target is a_true - (n_t - n_{t-1}): the last velocity's noise, of variance
  // sigma^2 per dimension, against acc_std_eff^2 = acc_std^2 + sigma^2 = 2 sigma^2 here, so the
  // expected loss is 0.5 (27 particles x 3 dims). Targets that also carried the position noise
  // n_t (variance 11 sigma^2 for 5 velocities) would give about 6.
  std::mt19937_64 rng(4);
  std::normal_distribution<double> normal(0.0, 1.0);
  const int K = c.features.num_velocities;
  const Eigen::Index n = static_cast<Eigen::Index>(scene->positions.dims[1]);
  Trainer::Sample noisy{0, 6, std::vector<Positions>(static_cast<std::size_t>(K + 1), Positions::Zero(n, 3))};
  Positions nv = Positions::Zero(n, 3);
  for (int k = 1; k <= K; ++k) {
    for (Eigen::Index i = 0; i < n; ++i)
      for (int d = 0; d < 3; ++d) nv(i, d) += normal(rng) * s.noise_std / std::sqrt(double(K));
    noisy.noise[static_cast<std::size_t>(k)] = noisy.noise[static_cast<std::size_t>(k - 1)] + nv;
  }
  const double loss = t.sample_loss(*scene, noisy, nullptr, 1.0f, 0);
  EXPECT_GT(loss, 0.25);
  EXPECT_LT(loss, 0.9);
}

TEST(Trainer, LidWeightScalesTheLossOfParticlesBelowTheLidOnly) {
  // The lattice of ballistic_scene (z in [0.58, 0.70]) is far below the lid at z = 1 of
  // tiny_config; squeezed to z in [0.92, 0.98] every particle is within alpha = R = 0.09 of it,
  // and far from the sphere (F > R), so the weight is lid_lambda for all of them.
  Model<float> m(tiny_config());
  const auto low = scenes(1, 1)[0];
  auto high = std::make_shared<TrainingScene>(*low);
  for (std::size_t k = 2; k < high->positions.data.size(); k += 3)
    high->positions.data[k] = static_cast<float>(0.92 + 0.5 * (high->positions.data[k] - 0.58));
  auto loss = [&](const TrainingScene& scene, double lid_lambda) {
    return weighted_loss(m, low, scene, [&](TrainingSettings& s) { s.lid_lambda = lid_lambda; });
  };
  const double low1 = loss(*low, 1.0), high1 = loss(*high, 1.0);
  ASSERT_GT(low1, 0.0);
  ASSERT_GT(high1, 0.0);
  EXPECT_EQ(loss(*low, 7.0), low1);
  EXPECT_NEAR(loss(*high, 7.0), 7.0 * high1, 1e-12 * high1);
  TrainingSettings bad = tiny_settings();
  bad.lid_lambda = 0.0;
  EXPECT_THROW(Trainer(m, {low}, {}, bad), Error);
}

TEST(Trainer, ImpactWeightScalesTheLossOfParticlesMovingFastIntoAWallOnly) {
  // Squeezed to z in [0.02, 0.08], the lattice of ballistic_scene lies within alpha = R = 0.09 of
  // the floor of tiny_config (and far from the sphere and the other walls), falling at about
  // 0.5 * 5.5 * 2e-4 m per frame = 0.11 m/s at frame 6 (dt = 5 ms): every particle is weighted
  // impact_lambda at impact_speed 0.05 m/s and none at 0.5 m/s. The unsqueezed lattice at
  // z = 0.6 falls as fast but is far from every wall.
  Model<float> m(tiny_config());
  ASSERT_EQ(m.config().dt, 0.005);
  const auto high = scenes(1, 1)[0];
  auto low = std::make_shared<TrainingScene>(*high);
  for (std::size_t k = 2; k < low->positions.data.size(); k += 3)
    low->positions.data[k] = static_cast<float>(0.02 + 0.5 * (low->positions.data[k] - 0.58));
  auto loss = [&](const TrainingScene& scene, double impact_lambda, double impact_speed) {
    return weighted_loss(m, high, scene, [&](TrainingSettings& s) {
      s.impact_lambda = impact_lambda;
      s.impact_speed = impact_speed;
    });
  };
  const double low1 = loss(*low, 1.0, 0.05), high1 = loss(*high, 1.0, 0.05);
  ASSERT_GT(low1, 0.0);
  ASSERT_GT(high1, 0.0);
  EXPECT_NEAR(loss(*low, 7.0, 0.05), 7.0 * low1, 1e-12 * low1);
  EXPECT_EQ(loss(*low, 7.0, 0.5), low1);
  EXPECT_EQ(loss(*high, 7.0, 0.05), high1);
  TrainingSettings bad = tiny_settings();
  bad.impact_lambda = 0.0;
  EXPECT_THROW(Trainer(m, {high}, {}, bad), Error);
  bad = tiny_settings();
  bad.impact_speed = -1.0;
  EXPECT_THROW(Trainer(m, {high}, {}, bad), Error);
}

TEST(Trainer, FreeWeightScalesTheLossOfParticlesTouchingNothingOnly) {
  // The lattice of ballistic_scene (spacing 0.04 m < R = 0.09 m) has neighbours everywhere.
  // Spread 6x about (0.5, 0.5, 0.5), spacing 0.24 m less 6x the jitter and drift (0.13 m at most),
  // no particle has another within R, all are far from the sphere (F > 0.3 m) and from the walls
  // (x, y in [0.19, 0.81], z in [0.2, 0.78] of [0, 1]): every one is weighted free_lambda.
  Model<float> m(tiny_config());
  const auto lattice = scenes(1, 1)[0];
  auto spread = std::make_shared<TrainingScene>(*lattice);
  const Eigen::Vector3d centre(0.39, 0.39, 0.64);
  for (std::size_t k = 0; k < spread->positions.data.size(); ++k) {
    const double c = centre[static_cast<Eigen::Index>(k % 3)];
    spread->positions.data[k] = static_cast<float>(0.5 + 6.0 * (spread->positions.data[k] - c));
  }
  auto loss = [&](const TrainingScene& scene, double free_lambda) {
    return weighted_loss(m, lattice, scene, [&](TrainingSettings& s) { s.free_lambda = free_lambda; });
  };
  const double lattice1 = loss(*lattice, 1.0), spread1 = loss(*spread, 1.0);
  ASSERT_GT(lattice1, 0.0);
  ASSERT_GT(spread1, 0.0);
  EXPECT_EQ(loss(*lattice, 7.0), lattice1);
  EXPECT_NEAR(loss(*spread, 7.0), 7.0 * spread1, 1e-12 * spread1);
  // Moved 0.2 m down, the bottom layer (z about 0.06) is within alpha of the floor and keeps
  // weight 1, the others stay free: the loss rises, but by less than 7 times.
  auto floor = std::make_shared<TrainingScene>(*spread);
  for (std::size_t k = 2; k < floor->positions.data.size(); k += 3)
    floor->positions.data[k] = static_cast<float>(floor->positions.data[k] - 0.2);
  const double floor1 = loss(*floor, 1.0), floor7 = loss(*floor, 7.0);
  EXPECT_GT(floor7, floor1 * 1.01);
  EXPECT_LT(floor7, 7.0 * floor1 * 0.99);
  TrainingSettings bad = tiny_settings();
  bad.free_lambda = 0.0;
  EXPECT_THROW(Trainer(m, {lattice}, {}, bad), Error);
}

TEST(Trainer, InwardWeightRaisesTheLossOfResidualsIntoTheSurfaceOnly) {
  // The lattice of ballistic_scene (z in [0.58, 0.70]) falls at g = -2e-4 m per frame^2, a target
  // of -0.71 in normalised units, and the untrained network predicts about 0: every residual points
  // up. Under a ceiling (solid above z = 0.71, outward normal down) the residuals of the particles
  // within alpha = 0.09 of it point into the surface, and the extra loss is (inward_lambda - 1)
  // times a positive sum; above a floor (solid below z = 0.57) they point away from it, and far
  // from any surface (the scene's sphere) nothing changes.
  Model<float> m(tiny_config());
  const auto far = scenes(1, 1)[0];
  auto ceiling = std::make_shared<TrainingScene>(*far), floor = std::make_shared<TrainingScene>(*far);
  ceiling->surface = std::make_shared<sdf::Plane>(Eigen::Vector3d(0, 0, -1), -0.71);
  floor->surface = std::make_shared<sdf::Plane>(Eigen::Vector3d(0, 0, 1), 0.57);
  auto loss = [&](const TrainingScene& scene, double inward_lambda) {
    return weighted_loss(m, far, scene, [&](TrainingSettings& s) { s.inward_lambda = inward_lambda; });
  };
  const double ceiling1 = loss(*ceiling, 1.0);
  ASSERT_GT(ceiling1, 0.0);
  const double extra4 = loss(*ceiling, 4.0) - ceiling1, extra7 = loss(*ceiling, 7.0) - ceiling1;
  EXPECT_GT(extra4, 0.1 * ceiling1);
  EXPECT_NEAR(extra7, 2.0 * extra4, 1e-9 * ceiling1);
  EXPECT_LT(extra7, 6.0 * ceiling1);  // at most every residual weighted 7 - 1 times more
  EXPECT_EQ(loss(*floor, 7.0), loss(*floor, 1.0));
  EXPECT_EQ(loss(*far, 7.0), loss(*far, 1.0));
  TrainingSettings bad = tiny_settings();
  bad.inward_lambda = 0.5;
  EXPECT_THROW(Trainer(m, {far}, {}, bad), Error);
}

// The multi-step loss (rollout_steps = S) of a model whose output is the ballistic scene's own
// acceleration plus a bias delta in z: the error of position s is delta s (s + 1) / 2 (the velocity
// error grows by delta per step), so L = (1 / S) sum_s (delta s (s + 1) / 2)^2 / acc_std_z^2 / 3,
// the one-step loss times sum_s (s (s + 1) / 2)^2 / S (74.2 for S = 5): what one step hides, five
// show. An exact output gives a zero loss at any S.
TEST(Trainer, RolloutLossGrowsWithTheBiasAsTheSquareOfTheSteps) {
  ModelConfig c = tiny_config();
  Model<float> m(c);
  const double g = -2e-4, delta = 2e-5;
  const Eigen::Index bias = m.params().index_of("decoder/linear_" + std::to_string(c.gnn.mlp_hidden_layers) + "/b");
  const auto set_output = [&](double az) {
    const Eigen::Vector3d a = m.normalize_acceleration(Eigen::Vector3d(0, 0, az));
    for (int d = 0; d < 3; ++d) m.params().view(bias)(0, d) = static_cast<float>(a[d]);
  };
  const auto scene = scenes(1, 1)[0];
  TrainingSettings s = tiny_settings();
  s.rollout_steps = 5;
  Trainer t(m, {scene}, {}, s);
  const Trainer::Sample clean{0, 6, {}};
  set_output(g);
  // Only the float storage of the positions separates the rollout from the scene.
  EXPECT_LT(t.rollout_loss(*scene, clean, 5, nullptr, 1.0f, 0), 1e-5);
  set_output(g + delta);
  const double one = t.sample_loss(*scene, clean, nullptr, 1.0f, 0);
  const double acc_std_z = c.acc_std.z();
  EXPECT_NEAR(one, delta * delta / (acc_std_z * acc_std_z) / 3, 2e-3 * one);
  for (const int S : {1, 2, 5}) {
    double expected = 0;
    for (int k = 1; k <= S; ++k) expected += std::pow(delta * k * (k + 1) / 2, 2);
    expected /= S * acc_std_z * acc_std_z * 3;
    EXPECT_NEAR(t.rollout_loss(*scene, clean, S, nullptr, 1.0f, 0), expected, 2e-3 * expected) << "S = " << S;
  }
}

// With S = 1 the multi-step loss is the one-step loss, with its noise and near-surface weights, and
// so is its gradient (the adjoint rollout's weight gradient against the trainer's backward).
TEST(Trainer, OneStepRolloutLossIsTheOneStepLoss) {
  Model<float> m(tiny_config());
  m.init(5);
  auto scene = ballistic_scene(3, 12, 1);
  scene->surface = std::make_shared<sdf::Plane>(Eigen::Vector3d(0, 0, 1), 0.55);  // some within alpha
  Trainer t(m, {scene}, {}, tiny_settings());
  std::mt19937_64 rng(3);
  const int K = m.config().features.num_velocities;
  Trainer::Sample noisy{0, 6, std::vector<Positions>(static_cast<std::size_t>(K + 1), Positions::Zero(27, 3))};
  for (int k = 1; k <= K; ++k) noisy.noise[static_cast<std::size_t>(k)] = 1e-4 * Positions::Random(27, 3);
  ad::ParamBuffer<float> g1 = m.params().zeros_like(), gS = m.params().zeros_like();
  const double one = t.sample_loss(*scene, noisy, &g1, 0.5f, 0);
  const double roll = t.rollout_loss(*scene, noisy, 1, &gS, 0.5f, 0);
  ASSERT_GT(one, 0.0);
  EXPECT_NEAR(roll, one, 1e-5 * one);
  EXPECT_GT(g1.values().norm(), 0.0f);
  EXPECT_LT((g1.values() - gS.values()).norm(), 1e-4f * g1.values().norm());
}

// rollout_near_one_step: with the biased output of RolloutLossGrowsWithTheBiasAsTheSquareOfTheSteps
// (the error of position s is delta s (s + 1) / 2 for every particle) under a ceiling at z = 0.71,
// the lattice's top two layers stay within alpha = R of it over the 5 frames and keep the one-step
// term at weight lambda, the bottom layer keeps the 5-step mean: L = (18 lambda e_1^2 + 9 mean_s
// e_s^2) / (3 N acc_std^2). Far from every solid the flag changes nothing, bit for bit; where every
// particle is near, the loss and its weight gradient are the one-step ones.
TEST(Trainer, NearSolidsTheRolloutLossKeepsItsFirstStepOnly) {
  ModelConfig c = tiny_config();
  Model<float> m(c);
  m.init(5);
  const auto far = scenes(1, 1)[0];
  TrainingSettings plain = tiny_settings(), flagged = tiny_settings();
  plain.rollout_steps = flagged.rollout_steps = 5;
  flagged.rollout_near_one_step = true;
  Trainer tp(m, {far}, {}, plain), tf(m, {far}, {}, flagged);
  const Trainer::Sample clean{0, 6, {}};
  ad::ParamBuffer<float> gp = m.params().zeros_like(), gf = m.params().zeros_like();
  const double lp = tp.rollout_loss(*far, clean, 5, &gp, 1.0f, 0), lf = tf.rollout_loss(*far, clean, 5, &gf, 1.0f, 0);
  ASSERT_GT(lp, 0.0);
  EXPECT_EQ(lp, lf);
  EXPECT_TRUE((gp.values().array() == gf.values().array()).all());

  // Every particle within alpha of a plane through the lattice: the one-step loss and gradient.
  auto through = std::make_shared<TrainingScene>(*far);
  through->surface = std::make_shared<sdf::Plane>(Eigen::Vector3d(0, 0, 1), 0.64);
  ad::ParamBuffer<float> g1 = m.params().zeros_like(), g5 = m.params().zeros_like();
  const double one = tf.rollout_loss(*through, clean, 1, &g1, 1.0f, 0);
  const double five = tf.rollout_loss(*through, clean, 5, &g5, 1.0f, 0);
  ASSERT_GT(one, 0.0);
  EXPECT_NEAR(five, one, 1e-6 * one);
  EXPECT_GT(g1.values().norm(), 0.0f);
  EXPECT_LT((g1.values() - g5.values()).norm(), 1e-5f * g1.values().norm());
  EXPECT_GT(tp.rollout_loss(*through, clean, 5, nullptr, 1.0f, 0), 1.5 * one);  // unflagged: all 5 steps

  // A ceiling: 18 near (weight lambda), 9 far; an uninitialised model's output is its last bias.
  Model<float> biased(c);
  const double g = -2e-4, delta = 2e-5;
  const Eigen::Index bias = biased.params().index_of("decoder/linear_" + std::to_string(c.gnn.mlp_hidden_layers) + "/b");
  const Eigen::Vector3d a = biased.normalize_acceleration(Eigen::Vector3d(0, 0, g + delta));
  for (int d = 0; d < 3; ++d) biased.params().view(bias)(0, d) = static_cast<float>(a[d]);
  Trainer bp(biased, {far}, {}, plain), bf(biased, {far}, {}, flagged);
  auto ceiling = std::make_shared<TrainingScene>(*far);
  ceiling->surface = std::make_shared<sdf::Plane>(Eigen::Vector3d(0, 0, -1), -0.71);
  double mean_sq = 0;
  for (int k = 1; k <= 5; ++k) mean_sq += std::pow(delta * k * (k + 1) / 2, 2) / 5;
  const double acc2 = c.acc_std.z() * c.acc_std.z(), lambda = flagged.lambda;
  const double expected = (18 * lambda * delta * delta + 9 * mean_sq) / (3 * 27 * acc2);
  const double expected_plain = (18 * lambda + 9) * mean_sq / (3 * 27 * acc2);
  EXPECT_NEAR(bf.rollout_loss(*ceiling, clean, 5, nullptr, 1.0f, 0), expected, 2e-3 * expected);
  EXPECT_NEAR(bp.rollout_loss(*ceiling, clean, 5, nullptr, 1.0f, 0), expected_plain, 2e-3 * expected_plain);

  TrainingSettings bad = tiny_settings();
  bad.rollout_near_one_step = true;  // with the one-step loss
  EXPECT_THROW(Trainer(m, {far}, {}, bad), Error);
}

// Multi-step training: its settings are checked, it learns, and it does not depend on the thread count.
TEST(Trainer, MultiStepTrainingLearnsAndIsThreadIndependent) {
  const auto run = [](int threads, int steps, double* v0, double* v1) {
    omp_set_num_threads(threads);
    Model<float> m(tiny_config());
    m.init(5);
    TrainingSettings s = tiny_settings();
    s.rollout_steps = 3;
    Trainer t(m, scenes(3, 1), scenes(1, 100), s);
    if (v0) *v0 = t.validation_loss();
    for (int i = 0; i < steps; ++i) t.step();
    if (v1) *v1 = t.validation_loss();
    omp_set_num_threads(1);
    return Eigen::VectorXf(m.params().values());
  };
  double v0 = 0, v1 = 0;
  run(1, 300, &v0, &v1);
  EXPECT_LT(v1, 0.2 * v0) << "validation loss " << v0 << " -> " << v1;
  const Eigen::VectorXf a = run(1, 4, nullptr, nullptr), b = run(2, 4, nullptr, nullptr);
  EXPECT_TRUE((a.array() == b.array()).all());

  Model<float> m(tiny_config());
  TrainingSettings bad = tiny_settings();
  bad.rollout_steps = 0;
  EXPECT_THROW(Trainer(m, scenes(1, 1), {}, bad), Error);
  bad.rollout_steps = 3;
  bad.inward_lambda = 2.0;
  EXPECT_THROW(Trainer(m, scenes(1, 1), {}, bad), Error);
  bad.inward_lambda = 1.0;
  bad.rollout_steps = 6;  // 12 frames hold num_velocities + 1 + 6 = 12: one sample frame
  EXPECT_NO_THROW(Trainer(m, scenes(1, 1), {}, bad));
  bad.rollout_steps = 7;
  EXPECT_THROW(Trainer(m, scenes(1, 1), {}, bad), Error);
}

// The weights' moving average: it follows w_avg <- d w_avg + (1 - d) w from the start weights,
// leaves the training itself unchanged, survives a checkpoint, and starts from the current weights
// when resuming a checkpoint without one.
TEST(Trainer, WeightAverageFollowsItsRecursionAndResumes) {
  omp_set_num_threads(1);
  const Eigen::VectorXf plain = train_steps(1, 6);
  Model<float> m(tiny_config());
  m.init(5);
  TrainingSettings s = tiny_settings();
  s.ema_decay = 0.9;
  Trainer t(m, scenes(3, 1), {}, s);
  Eigen::VectorXf expected = m.params().values();
  for (int i = 0; i < 6; ++i) {
    t.step();
    expected = 0.9f * expected + 0.1f * m.params().values();
  }
  EXPECT_TRUE((m.params().values().array() == plain.array()).all());  // the training is unchanged
  ASSERT_EQ(t.average_weights().size(), m.params().size());
  EXPECT_LT((t.average_weights() - expected).cwiseAbs().maxCoeff(), 1e-6f);
  EXPECT_GT((t.average_weights() - m.params().values()).cwiseAbs().maxCoeff(), 1e-6f);

  const fs::path file = fs::temp_directory_path() / "surfsup_training_test_ema.h5";
  Checkpoint c = round_trip(t, m, file);
  ASSERT_TRUE(c.training.has_value());
  EXPECT_TRUE((c.training->ema.array() == t.average_weights().array()).all());
  Trainer resumed(c.model, scenes(3, 1), {}, s);
  resumed.restore_state(*c.training);
  EXPECT_TRUE((resumed.average_weights().array() == t.average_weights().array()).all());
  c.training->ema.resize(0);  // an older checkpoint: the average starts from its weights
  Trainer older(c.model, scenes(3, 1), {}, s);
  older.restore_state(*c.training);
  EXPECT_TRUE((older.average_weights().array() == c.model.params().values().array()).all());
  fs::remove(file);

  TrainingSettings bad = tiny_settings();
  bad.ema_decay = 1.0;
  EXPECT_THROW(Trainer(m, scenes(1, 1), {}, bad), Error);
  EXPECT_EQ(Trainer(m, scenes(1, 1), {}, tiny_settings()).average_weights().size(), 0);
}

// A model file written by hand from `config` attributes with a wrong value (attr "" changes none).
void write_bad_checkpoint(const fs::path& file, const Model<float>& m, const std::string& attr, std::int64_t value) {
  const fs::path good = file.string() + ".good.h5";
  save_checkpoint(good, m);
  io::H5File in = io::H5File::open(good, kModelSchema, kModelVersion);
  io::H5File out = io::H5File::create(file, kModelSchema, kModelVersion);
  io::Group ci = in.group("config");
  io::Group co = out.create_group("config");
  for (const char* a : {"mode", "container_lo", "container_hi", "vel_mean", "vel_std", "acc_mean", "acc_std"}) {
    if (std::string(a) == "mode") co.set_attr(a, ci.get_attr<std::string>(a));
    else co.set_attr(a, ci.get_attr<std::vector<double>>(a));
  }
  for (const char* a : {"radius", "dt", "particle_radius"}) co.set_attr(a, ci.get_attr<double>(a));
  for (const char* a : {"num_velocities", "wall_features", "message_passing", "mlp_hidden_layers", "surface_particles"})
    co.set_attr(a, attr == a ? static_cast<int>(value) : ci.get_attr<int>(a));
  for (const char* a : {"latent", "node_in", "edge_in", "out_dim"})
    co.set_attr(a, attr == a ? value : ci.get_attr<std::int64_t>(a));
  io::Group pi = in.group("params"), po = out.create_group("params");
  po.write("values", pi.read<Eigen::VectorXf>("values"));
  io::Group si = pi.group("slices"), so = po.create_group("slices");
  so.write_string("names", si.read_string("names"));
  for (const char* a : {"rows", "cols", "offset"}) so.write(a, si.read<std::vector<std::int64_t>>(a));
  out.commit();
  fs::remove(good);
}

std::string load_error(const fs::path& file) {
  try {
    load_model(file);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(Checkpoint, RoundTripKeepsConfigAndWeights) {
  Model<float> m(tiny_config());
  m.init(9);
  const fs::path file = fs::temp_directory_path() / "surfsup_checkpoint_roundtrip.h5";
  save_checkpoint(file, m);
  const Checkpoint c = load_checkpoint(file);
  EXPECT_FALSE(c.training.has_value());
  EXPECT_TRUE((c.model.params().values().array() == m.params().values().array()).all());
  EXPECT_EQ(c.model.config().features.vel_std, m.config().features.vel_std);
  EXPECT_EQ(c.model.config().gnn.latent, m.config().gnn.latent);
  fs::remove(file);
}

// The flags added after the first models (the taper, the envelope) round-trip; a file without
// them (written before they existed, as write_bad_checkpoint writes) is a model trained without.
TEST(Checkpoint, LaterFlagsRoundTripAndDefaultToOffInOlderFiles) {
  ModelConfig config = tiny_config();
  config.features.sdf_gradient_taper = true;
  config.features.smooth_clip = true;
  config.features.sdf_gradient_stencil = 0.004;
  config.gnn.edge_envelope = true;
  Model<float> m(config);
  m.init(9);
  const fs::path file = fs::temp_directory_path() / "surfsup_checkpoint_flags.h5";
  save_checkpoint(file, m);
  const ModelConfig loaded = load_model(file).config();
  EXPECT_TRUE(loaded.features.sdf_gradient_taper);
  EXPECT_TRUE(loaded.features.smooth_clip);
  EXPECT_EQ(loaded.features.sdf_gradient_stencil, 0.004);
  EXPECT_TRUE(loaded.gnn.edge_envelope);
  const fs::path older = fs::temp_directory_path() / "surfsup_checkpoint_no_flags.h5";
  write_bad_checkpoint(older, m, "", 0);  // copies every attribute but the later flags
  {
    const io::H5File h = io::H5File::open(older, kModelSchema, kModelVersion);
    EXPECT_FALSE(h.group("config").has_attr("sdf_gradient_taper"));
    EXPECT_FALSE(h.group("config").has_attr("edge_envelope"));
    EXPECT_FALSE(h.group("config").has_attr("smooth_clip"));
    EXPECT_FALSE(h.group("config").has_attr("history_accelerations"));
    EXPECT_FALSE(h.group("config").has_attr("sdf_gradient_stencil"));
  }
  const ModelConfig old = load_model(older).config();
  EXPECT_FALSE(old.features.sdf_gradient_taper);
  EXPECT_FALSE(old.features.smooth_clip);
  EXPECT_FALSE(old.gnn.edge_envelope);
  EXPECT_FALSE(old.features.history_accelerations);
  EXPECT_EQ(old.features.sdf_gradient_stencil, 0.0);  // the exact gradient
  fs::remove(file);
  fs::remove(older);
}

// The pairwise decoder: the flag (features' nearness column and the decoder) and the gravity its
// offset comes from round-trip, and the loaded model computes what the saved one did.
TEST(Checkpoint, PairwiseForcesRoundTripWithTheirGravity) {
  ModelConfig config = tiny_config();
  config.features.nearness_feature = true;
  config.gnn.node_in = FeatureBuilder(config.features).node_dim();
  config.gnn.pairwise_decoder = true;
  config.gravity = Eigen::Vector3d(0.0, 0.3, -9.7);
  Model<float> m(config);
  m.init(9);
  const fs::path file = fs::temp_directory_path() / "surfsup_checkpoint_pairwise.h5";
  save_checkpoint(file, m);
  const Model<float> back = load_model(file);
  EXPECT_TRUE(back.config().features.nearness_feature);
  EXPECT_TRUE(back.config().gnn.pairwise_decoder);
  EXPECT_EQ(back.config().gravity, config.gravity);
  EXPECT_EQ(back.gnn().config().gate_column, FeatureBuilder(config.features).layout().nearness);
  EXPECT_EQ(back.gnn().config().out_offset, m.gnn().config().out_offset);
  EXPECT_NE(back.gnn().config().out_offset[2], 0.0);
  EXPECT_EQ(back.params().values(), m.params().values());
  EXPECT_EQ(back.config().features.nearness_onset, 0.0);  // not written when 0
  EXPECT_FALSE(back.config().features.contact_normals);
  config.features.nearness_onset = 0.5;
  config.features.contact_normals = true;
  config.gnn.node_in = FeatureBuilder(config.features).node_dim();
  save_checkpoint(file, Model<float>(config));
  const Model<float> contact = load_model(file);
  EXPECT_EQ(contact.config().features.nearness_onset, 0.5);
  EXPECT_TRUE(contact.config().features.contact_normals);
  EXPECT_EQ(contact.gnn().config().contact_column, FeatureBuilder(config.features).layout().contact);
  EXPECT_EQ(contact.gnn().config().gate_column, -1);
  EXPECT_FALSE(contact.config().features.contact_head);
  config.features.contact_normals = false;
  config.features.contact_head = true;
  config.gnn.node_in = FeatureBuilder(config.features).node_dim();
  Model<float> with_head(config);
  with_head.init(4);
  save_checkpoint(file, with_head);
  const Model<float> head = load_model(file);
  EXPECT_TRUE(head.config().features.contact_head);
  EXPECT_EQ(head.gnn().config().contact_slot_column, FeatureBuilder(config.features).layout().contact_slots);
  EXPECT_EQ(head.gnn().config().contact_slots, 7);
  EXPECT_EQ(head.gnn().config().gate_column, -1);
  EXPECT_EQ(head.params().values(), with_head.params().values());
  EXPECT_EQ(head.gnn().config().contact_step, ContactStep::kFree);
  for (const ContactStep step : {ContactStep::kInelastic, ContactStep::kPassive}) {
    config.gnn.contact_step = step;
    save_checkpoint(file, Model<float>(config));
    const Model<float> stepped = load_model(file);
    EXPECT_EQ(stepped.gnn().config().contact_step, step);
    EXPECT_EQ(stepped.gnn().config().contact_speed_scale, config.features.vel_std.mean());
    EXPECT_EQ(stepped.gnn().config().contact_softness, config.gravity.norm() * config.dt * config.dt);
    EXPECT_EQ(stepped.gnn().config().contact_restitution, 1.0);  // absent: elastic
  }
  // The passive step's restitution round-trips; on another step it is refused.
  config.gnn.contact_restitution = 0.25;
  save_checkpoint(file, Model<float>(config));
  EXPECT_EQ(load_model(file).gnn().config().contact_restitution, 0.25);
  config.gnn.contact_step = ContactStep::kInelastic;
  EXPECT_THROW(Model<float>{config}, Error);
  config.gnn.contact_step = ContactStep::kPassive;
  config.gnn.contact_restitution = 1.5;
  EXPECT_THROW(Model<float>{config}, Error);
  config.gnn.contact_restitution = 1.0;
  config.gnn.contact_step = ContactStep::kFree;
  config.features.contact_head = false;
  config.gnn.node_in = FeatureBuilder(config.features).node_dim();
  // A config that sets the derived fields itself is refused.
  ModelConfig bad = config;
  bad.gnn.gate_column = 0;
  EXPECT_THROW(bad.validate(), Error);
  bad = config;
  bad.features.nearness_feature = false;
  bad.gnn.node_in = FeatureBuilder(bad.features).node_dim();
  EXPECT_THROW(bad.validate(), Error);
  fs::remove(file);
}

// history_accelerations widens the node features; the flag and its scale (the model's acc_std,
// set by set_normalization) round-trip.
TEST(Checkpoint, HistoryAccelerationsRoundTripWithTheirScale) {
  ModelConfig config = tiny_config();
  config.features.history_accelerations = true;
  DatasetStatistics stats;
  stats.vel_std = Eigen::Vector3d::Constant(2e-3);
  stats.acc_std = Eigen::Vector3d(1e-4, 2e-4, 3e-4);
  set_normalization(config, stats, 1e-4);
  EXPECT_EQ(config.features.acc_scale, config.acc_std);
  config.gnn.node_in = FeatureBuilder(config.features).node_dim();
  EXPECT_EQ(config.gnn.node_in, tiny_config().gnn.node_in + 3 * (config.features.num_velocities - 1));
  Model<float> m(config);
  m.init(4);
  const fs::path file = fs::temp_directory_path() / "surfsup_checkpoint_accel.h5";
  save_checkpoint(file, m);
  const ModelConfig loaded = load_model(file).config();
  EXPECT_TRUE(loaded.features.history_accelerations);
  EXPECT_EQ(loaded.features.acc_scale, config.acc_std);
  EXPECT_EQ(loaded.gnn.node_in, config.gnn.node_in);
  fs::remove(file);
}

TEST(Checkpoint, MismatchedOrCorruptFilesGiveNamedErrors) {
  Model<float> m(tiny_config());
  m.init(9);
  const fs::path dir = fs::temp_directory_path();
  // A parameter table that the config does not build (latent changed).
  const fs::path wrong_latent = dir / "surfsup_checkpoint_wrong_latent.h5";
  write_bad_checkpoint(wrong_latent, m, "latent", 12);
  EXPECT_NE(load_error(wrong_latent).find("parameter"), std::string::npos) << load_error(wrong_latent);
  // A config that does not describe a valid model (node_in differs from the features).
  const fs::path wrong_in = dir / "surfsup_checkpoint_wrong_node_in.h5";
  write_bad_checkpoint(wrong_in, m, "node_in", 30);
  EXPECT_NE(load_error(wrong_in).find("node_in"), std::string::npos) << load_error(wrong_in);
  // Another schema.
  const fs::path other = dir / "surfsup_checkpoint_other_schema.h5";
  {
    io::H5File f = io::H5File::create(other, "surfsup.trajectory", 1);
    f.commit();
  }
  EXPECT_NE(load_error(other).find("schema"), std::string::npos) << load_error(other);
  // Truncated file.
  const fs::path cut = dir / "surfsup_checkpoint_truncated.h5";
  save_checkpoint(cut, m);
  fs::resize_file(cut, fs::file_size(cut) / 2);
  EXPECT_NE(load_error(cut).find(cut.string()), std::string::npos) << load_error(cut);
  for (const auto& f : {wrong_latent, wrong_in, other, cut}) fs::remove(f);
}

}  // namespace
}  // namespace surfsup::model
