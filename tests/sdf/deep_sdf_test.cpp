#include "sdf/deep_sdf_fit.h"

#include <filesystem>

#include <gtest/gtest.h>

#include "core/error.h"
#include "sdf/marching_cubes.h"
#include "sdf/primitives.h"
#include "tests/ad/expect_vjp.h"

namespace surfsup::sdf {
namespace {
namespace fs = std::filesystem;

ShapeSamples samples_of(const Sdf& shape, const std::string& name, int near = 600, int volume = 300, int domain = 0,
                        const Aabb& domain_box = {}) {
  const io::TriangleMesh mesh = mesh_sdf(shape, Eigen::Vector3d::Constant(-0.4), Eigen::Vector3d::Constant(0.4), 24);
  ShapeSampleSettings s;
  s.domain = domain;
  s.domain_box = domain_box;
  s.near = near;
  s.volume = volume;
  s.surface = 50;
  s.near_sigma = 0.01;
  s.far_sigma = 0.05;
  return sample_shape(mesh, s, name, "test");
}

std::vector<ShapeSamples> three_shapes() {
  return {samples_of(Sphere(0.2), "sphere"), samples_of(Box(Eigen::Vector3d(0.5, 0.3, 0.2)), "box"),
          samples_of(Sphere(0.12), "small_sphere")};
}

DeepSdfFitSettings tiny(int steps = 100) {
  DeepSdfFitSettings s;
  s.width = 12;
  s.depth = 2;
  s.code_dim = 3;
  s.first_omega = 3;
  s.hidden_omega = 3;
  s.steps = steps;
  s.shapes_per_batch = 2;
  s.points_per_shape = 64;
  s.clamp = 1.0;  // most points unclamped: the check sees the network's derivatives
  s.code_reg = 0.3;
  s.code_init_std = 0.2;
  return s;
}

// The loss's gradient in double against central differences, for the weights and the codes
// (the clamp's corners are measure zero; points are kept away from them by the wide clamp).
TEST(DeepSdfFit, GradientMatchesCentralDifferences) {
  const std::vector<ShapeSamples> shapes = three_shapes();
  const DeepSdfFitter fit(shapes, tiny(), "test");
  Points x(30, 3);
  std::vector<int> shape(30);
  Eigen::VectorXd d(30);
  for (int i = 0; i < 30; ++i) {
    const ShapeSamples& s = shapes[static_cast<std::size_t>(i % 3)];
    x.row(i) = s.points.row(7 * i);
    d[i] = s.sdf[7 * i];
    shape[static_cast<std::size_t>(i)] = i % 3;
  }
  const Eigen::VectorXd p0 = fit.flat_params();
  const ad::GradcheckFunction f = [&](const Eigen::VectorXd& p) {
    return Eigen::VectorXd::Constant(1, fit.loss_and_gradient(p, x, shape, d, nullptr));
  };
  const ad::GradcheckVjp vjp = [&](const Eigen::VectorXd& p, const Eigen::VectorXd& w) {
    Eigen::VectorXd g;
    fit.loss_and_gradient(p, x, shape, d, &g);
    return Eigen::VectorXd(w[0] * g);
  };
  ad::GradcheckOptions options;
  options.rel_step = 1e-6;
  ad::test::expect_vjp_matches_fd(f, vjp, p0, options, 1e-6);
}

// decode(z) is the family at code z: the same values as the network with z in the first layer,
// written out here.
TEST(DeepSdfFamily, DecodeIsTheFamilyAtThatCode) {
  const DeepSdfFitter fit(three_shapes(), tiny(), "test");
  const DeepSdfFamily fam = fit.family();
  const Eigen::VectorXd z = fam.codes.row(1).transpose();
  NeuralSdf dbl(fam.decode(z));
  dbl.set_float_kernels(false);
  Points p(5, 3);
  p << 0, 0, 0, 0.1, -0.2, 0.05, -0.2, 0.1, 0.2, 0.2, 0.2, -0.1, 0.05, 0.0, -0.25;  // inside the network's box
  Eigen::VectorXd F;
  dbl.values(p, F);
  for (Eigen::Index i = 0; i < p.rows(); ++i) {
    Eigen::VectorXd h = (p.row(i).transpose() - fam.net.centre) / fam.net.scale;
    for (int l = 0; l < fam.net.depth(); ++l) {
      Eigen::VectorXd a = fam.net.W[static_cast<std::size_t>(l)] * h + fam.net.b[static_cast<std::size_t>(l)];
      if (l == 0) a += fam.Wz * z;
      h = (a * (l == 0 ? fam.net.first_omega : fam.net.hidden_omega)).array().sin().matrix();
    }
    const double f = (fam.net.W.back() * h)(0) + fam.net.b.back()(0);
    EXPECT_NEAR(F[i], fam.net.scale * f, 1e-12) << i;
  }
  EXPECT_THROW(fam.decode(Eigen::VectorXd::Zero(2)), Error);
}

// A fit long and wide enough to learn three small shapes (600 steps of a 2 x 32 network), at `omega`.
DeepSdfFitSettings learning_fit(double omega) {
  DeepSdfFitSettings s = tiny(600);
  s.width = 32;
  s.first_omega = omega;
  s.hidden_omega = omega;
  s.clamp = 0.1;
  s.code_reg = 1e-4;
  s.code_init_std = 0.01;
  s.points_per_shape = 256;
  s.shapes_per_batch = 3;
  s.lr_initial = 3e-3;
  s.lr_final = 3e-4;
  return s;
}

// A small family learns three shapes apart (each code decodes to its own shape: inside at the
// centre, the right size), and a held-out sphere is reconstructed by optimising a code alone.
TEST(DeepSdfFit, LearnsShapesApartAndReconstructsOne) {
  const DeepSdfFitSettings s = learning_fit(5);
  DeepSdfFitter fit(three_shapes(), s, "test");
  double first = 0, last = 0;
  for (int k = 0; k < s.steps; ++k) {
    const double l = fit.step();
    if (k < 20) first += l / 20;
    if (k >= s.steps - 20) last += l / 20;
  }
  EXPECT_LT(last, 0.25 * first) << "first " << first << " last " << last;
  const DeepSdfFamily fam = fit.family();
  const auto value = [&](const std::string& name, const Eigen::RowVector3d& q) {
    NeuralSdf n(fam.decode(fam.code_of(name)));
    Eigen::VectorXd F;
    n.values(Points(q), F);
    return F[0];
  };
  // At 0.16 m along x: inside the large sphere (r 0.2) and the box (0.25), outside the small sphere (0.12).
  EXPECT_LT(value("sphere", Eigen::RowVector3d(0.16, 0, 0)), 0);
  EXPECT_LT(value("box", Eigen::RowVector3d(0.16, 0, 0)), 0);
  EXPECT_GT(value("small_sphere", Eigen::RowVector3d(0.16, 0, 0)), 0);
  // Along z at 0.13: inside the sphere, outside the box (half-height 0.1).
  EXPECT_LT(value("sphere", Eigen::RowVector3d(0, 0, 0.13)), 0);
  EXPECT_GT(value("box", Eigen::RowVector3d(0, 0, 0.13)), 0);
  EXPECT_THROW(fam.code_of("cone"), Error);
  // A held-out sphere of radius 0.16: its reconstructed code fits it better than the zero code
  // and than the training spheres' codes.
  const ShapeSamples held = samples_of(Sphere(0.16), "held");
  double fitted = 0;
  const Eigen::VectorXd z = reconstruct_code(fam, held, 300, 1e-2, 256, s.clamp, s.code_reg, 3, &fitted);
  ASSERT_EQ(z.size(), 3);
  const auto loss_with = [&](const Eigen::VectorXd& code) {
    NeuralSdf n(fam.decode(code));
    Eigen::VectorXd F;
    n.values(held.points, F);
    double l = 0;
    for (Eigen::Index i = 0; i < F.size(); ++i)
      l += std::abs(std::clamp(F[i], -s.clamp, s.clamp) - std::clamp(held.sdf[i], -s.clamp, s.clamp));
    return l / static_cast<double>(F.size());
  };
  const double l_fit = loss_with(z);
  EXPECT_LT(l_fit, loss_with(Eigen::VectorXd::Zero(3)));
  EXPECT_LT(l_fit, loss_with(fam.code_of("sphere")));
  EXPECT_LT(l_fit, loss_with(fam.code_of("small_sphere")));
}

// With domain points the network's box is the samples' domain, and a small shape decodes with no
// solid anywhere in that box away from it (where its own padded box has no samples). Shapes
// sampled in different domains are refused.
TEST(DeepSdfFit, DomainPointsAreTheNetworksBoxAndLeaveNoSolidAwayFromAShape) {
  const Aabb cube = family_cube(Eigen::Vector3d(-0.25, -0.15, -0.2), Eigen::Vector3d(0.25, 0.15, 0.2), 0.1).box();
  const auto shapes = [&](int domain) {
    return std::vector<ShapeSamples>{samples_of(Sphere(0.2), "sphere", 600, 300, domain, cube),
                                     samples_of(Box(Eigen::Vector3d(0.5, 0.3, 0.2)), "box", 600, 300, domain, cube),
                                     samples_of(Sphere(0.05), "tiny_sphere", 600, 300, domain, cube)};
  };
  // The families' frequency: with the same fit but no domain points (shapes(0)), 1877 of the 8896
  // points checked below decode as solid; at omega = 5 none do, so the check needs 30 to mean anything.
  const DeepSdfFitSettings s = learning_fit(30);
  DeepSdfFitter fit(shapes(600), s, "test");
  for (int k = 0; k < s.steps; ++k) fit.step();
  const DeepSdfFamily fam = fit.family();
  EXPECT_EQ(fam.net.centre, 0.5 * (cube.lo + cube.hi));
  EXPECT_DOUBLE_EQ(fam.net.scale, 0.5 * (cube.hi - cube.lo).maxCoeff());
  // The tiny sphere's padded box (the default padding 0.05) reaches 0.1 m from its centre; the
  // network's box 0.275 m. Every grid point of the box farther than 0.12 m from the centre is outside.
  NeuralSdf tiny_sphere(fam.decode(fam.code_of("tiny_sphere")));
  std::vector<Eigen::RowVector3d> far;
  for (int i = 0; i <= 20; ++i)
    for (int j = 0; j <= 20; ++j)
      for (int k = 0; k <= 20; ++k) {
        const Eigen::RowVector3d p = (cube.lo + (cube.hi - cube.lo).cwiseProduct(Eigen::Vector3d(i, j, k) / 20.0)).transpose();
        if (p.norm() > 0.12) far.push_back(p);
      }
  Points P(static_cast<Eigen::Index>(far.size()), 3);
  for (std::size_t i = 0; i < far.size(); ++i) P.row(static_cast<Eigen::Index>(i)) = far[i];
  Eigen::VectorXd F;
  tiny_sphere.values(P, F);
  EXPECT_GT(F.minCoeff(), 0.0) << "decoded solid " << (F.array() <= 0).count() << " of " << F.size() << " points";
  tiny_sphere.values(Points(Eigen::RowVector3d::Zero()), F);
  EXPECT_LT(F[0], 0.0);
  // Mixed and different domains are refused.
  std::vector<ShapeSamples> mixed = shapes(50);
  mixed[1] = samples_of(Box(Eigen::Vector3d(0.5, 0.3, 0.2)), "box");
  EXPECT_THROW(DeepSdfFitter(mixed, tiny(), "x"), Error);
  Aabb other = cube;
  other.hi[0] += 0.1;
  mixed[1] = samples_of(Box(Eigen::Vector3d(0.5, 0.3, 0.2)), "box", 600, 300, 50, other);
  EXPECT_THROW(DeepSdfFitter(mixed, tiny(), "x"), Error);
}

TEST(DeepSdfFit, ResumeRetracesAnUninterruptedFitBitwise) {
  const fs::path dir = fs::temp_directory_path() / "surfsup_deep_sdf_test";
  fs::create_directories(dir);
  DeepSdfFitter a(three_shapes(), tiny(10), "test"), b(three_shapes(), tiny(10), "test");
  for (int k = 0; k < 10; ++k) a.step();
  for (int k = 0; k < 4; ++k) {
    const double loss = b.step();
    b.record_curve(b.steps_done(), loss);
  }
  b.save(dir / "state.h5");
  DeepSdfFitter c(three_shapes(), tiny(10), "test");
  c.record_curve(99, 1.0);  // replaced by the file's curve
  c.resume(dir / "state.h5");
  EXPECT_EQ(c.steps_done(), 4);
  EXPECT_EQ(c.curve(), b.curve());  // the curve survives the resume, from step 1
  ASSERT_EQ(c.curve().size(), 4u);
  EXPECT_EQ(c.curve().front()[0], 1.0);
  for (int k = 4; k < 10; ++k) c.step();
  EXPECT_EQ(c.flat_params(), a.flat_params());
  DeepSdfFitSettings other = tiny(10);
  other.width = 13;
  DeepSdfFitter d(three_shapes(), other, "test");
  EXPECT_THROW(d.resume(dir / "state.h5"), Error);
  // The state file is a family file too.
  const DeepSdfFamily fam = DeepSdfFamily::load(dir / "state.h5");
  EXPECT_EQ(fam.names, (std::vector<std::string>{"sphere", "box", "small_sphere"}));
  EXPECT_EQ(fam.code_dim(), 3);
  EXPECT_NEAR(fam.codes(1, 2), b.family().codes(1, 2), 0);
  const auto near = fam.nearest(fam.codes.row(2).transpose(), 2);
  ASSERT_EQ(near.size(), 2u);
  EXPECT_EQ(near[0].first, 2);
  EXPECT_EQ(near[0].second, 0.0);
}

TEST(DeepSdfFit, SettingsAndShapesAreChecked) {
  DeepSdfFitSettings s = tiny();
  s.code_dim = 0;
  EXPECT_THROW(DeepSdfFitter(three_shapes(), s, "x"), Error);
  s = tiny();
  s.clamp = 0;
  EXPECT_THROW(DeepSdfFitter(three_shapes(), s, "x"), Error);
  EXPECT_THROW(DeepSdfFitter({}, tiny(), "x"), Error);
}

}  // namespace
}  // namespace surfsup::sdf
