#include "sdf/deep_sdf_shape.h"

#include <filesystem>
#include <random>

#include <gtest/gtest.h>

#include "core/error.h"
#include "core/toml_reader.h"
#include "sdf/deep_sdf_fit.h"
#include "sdf/marching_cubes.h"
#include "sdf/primitives.h"
#include "sdf/surface_toml.h"
#include "sdf/transform.h"
#include "tests/ad/expect_vjp.h"
#include "tests/sdf/tiny_deep_sdf_family.h"

namespace surfsup::sdf {
namespace {
namespace fs = std::filesystem;

const fs::path& family_file() { return test::tiny_deep_sdf_family("surfsup_deep_sdf_shape_test"); }

std::shared_ptr<DeepSdfShape> shape() {
  const auto fam = std::make_shared<DeepSdfFamily>(DeepSdfFamily::load(family_file()));
  auto s = std::make_shared<DeepSdfShape>(fam, family_file().string(), fam->code_of("box"), 2.0);
  s->set_float_kernels(false);
  return s;
}

// Points inside and outside the family's box (outside, F grows as |p - q|).
Points test_points(int n, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-0.45, 0.45);
  Points p(n, 3);
  for (int i = 0; i < n; ++i) p.row(i) << u(rng), u(rng), u(rng);
  return p;
}

TEST(DeepSdfShape, BatchedMethodsAreThePerPointNetwork) {
  const auto s = shape();
  const Points p = test_points(40, 1);
  Eigen::VectorXd F;
  Points G, Hu;
  s->values_and_gradients(p, F, G);
  const Points u = test_points(40, 2);
  s->hessian_times(p, u, Hu);
  for (Eigen::Index i = 0; i < p.rows(); ++i) {
    Vec3<Jet3> pj;
    for (int k = 0; k < 3; ++k) pj(k) = Jet3(p(i, k), k);
    const Jet3 v = s->eval(pj, -1);
    EXPECT_NEAR(F[i], v.a, 1e-12) << i;
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(G(i, k), v.v[k], 1e-11) << i;
  }
  // H u against central differences of the gradient.
  const double h = 1e-6;
  Eigen::VectorXd Fp, Fm;
  Points Gp, Gm;
  s->values_and_gradients(p + h * u, Fp, Gp);
  s->values_and_gradients(p - h * u, Fm, Gm);
  EXPECT_LT(((Gp - Gm) / (2 * h) - Hu).cwiseAbs().maxCoeff(), 1e-5 * (1 + Hu.cwiseAbs().maxCoeff()));
}

// vjp's dL_dtheta (one batched reverse pass over the tangent) against the base class's per-point
// Jets (param_jacobian, param_grad_dot) and against central differences in the code, in double;
// dL_dp against dL_dF grad F + H dL_dgrad.
TEST(DeepSdfShape, CodeVjpMatchesJetsAndCentralDifferences) {
  const auto s = shape();
  const Points p = test_points(60, 3);
  std::mt19937_64 rng(4);
  std::normal_distribution<double> nd(0.0, 1.0);
  Eigen::VectorXd dL_dF(60);
  Points dL_dgrad(60, 3);
  for (Eigen::Index i = 0; i < 60; ++i) {
    dL_dF[i] = nd(rng);
    for (int k = 0; k < 3; ++k) dL_dgrad(i, k) = nd(rng);
  }
  Eigen::VectorXd dz = Eigen::VectorXd::Zero(4);
  Points dp = Points::Zero(60, 3);
  s->vjp(p, dL_dF, dL_dgrad, &dp, &dz);
  Eigen::MatrixXd J, GD;
  s->Sdf::param_jacobian(p, J);
  s->Sdf::param_grad_dot(p, dL_dgrad, GD);
  const Eigen::VectorXd jets = J.transpose() * dL_dF + GD.colwise().sum().transpose();
  EXPECT_LT((dz - jets).cwiseAbs().maxCoeff(), 1e-10 * (1 + jets.cwiseAbs().maxCoeff())) << dz.transpose() << "\n" << jets.transpose();
  const Eigen::VectorXd z0 = s->code();
  const ad::GradcheckFunction f = [&](const Eigen::VectorXd& z) {
    s->set_params(z);
    Eigen::VectorXd F;
    Points G;
    s->values_and_gradients(p, F, G);
    return Eigen::VectorXd::Constant(1, dL_dF.dot(F) + (dL_dgrad.array() * G.array()).sum());
  };
  const ad::GradcheckVjp vjp = [&](const Eigen::VectorXd& z, const Eigen::VectorXd& w) {
    s->set_params(z);
    Eigen::VectorXd g = Eigen::VectorXd::Zero(4);
    s->vjp(p, dL_dF, dL_dgrad, nullptr, &g);
    return Eigen::VectorXd(w[0] * g);
  };
  ad::GradcheckOptions options;
  options.rel_step = 1e-6;
  ad::test::expect_vjp_matches_fd(f, vjp, z0, options, 1e-6);
  s->set_params(z0);
  Eigen::VectorXd F;
  Points G, Hu;
  s->values_and_gradients(p, F, G);
  s->hessian_times(p, dL_dgrad, Hu);
  const Points want = (G.array().colwise() * dL_dF.array()).matrix() + Hu;
  EXPECT_LT((dp - want).cwiseAbs().maxCoeff(), 1e-12 * (1 + want.cwiseAbs().maxCoeff()));
  // `which` picks entries; dL_dtheta adds.
  Eigen::VectorXd two = Eigen::VectorXd::Constant(2, 1.0);
  s->vjp(p, dL_dF, dL_dgrad, nullptr, &two, {3, 1});
  EXPECT_NEAR(two[0], 1.0 + dz[3], 1e-12);
  EXPECT_NEAR(two[1], 1.0 + dz[1], 1e-12);
  // dL_dgrad = 0: F's reverse pass alone (no tangent), J^T dL_dF; dL_dp = dL_dF grad F.
  Eigen::VectorXd dz0 = Eigen::VectorXd::Zero(4);
  Points dp0 = Points::Zero(60, 3);
  s->vjp(p, dL_dF, Points::Zero(60, 3), &dp0, &dz0);
  const Eigen::VectorXd first = J.transpose() * dL_dF;
  EXPECT_LT((dz0 - first).cwiseAbs().maxCoeff(), 1e-10 * (1 + first.cwiseAbs().maxCoeff())) << dz0.transpose() << "\n" << first.transpose();
  EXPECT_LT((dp0 - (G.array().colwise() * dL_dF.array()).matrix()).cwiseAbs().maxCoeff(), 1e-12);
}

// Placed by a Transform (as a design problem places the chair), the code's VJP goes through the
// shape's batched pass (Transform::vjp hands the child its own adjoints) and agrees with the Jets
// of the whole tree, the transform's own parameters included.
TEST(DeepSdfShape, CodeVjpThroughATransformMatchesTheJets) {
  const auto placed = std::make_shared<Transform>(shape(), Eigen::Vector3d(0.5, 0.4, 0.3), Eigen::Vector3d(0.2, 0.1, 1.0), 0.7, 1.3);
  const Points p = test_points(50, 5).array() + 0.4;
  std::mt19937_64 rng(6);
  std::normal_distribution<double> nd(0.0, 1.0);
  Eigen::VectorXd dL_dF(50);
  Points dL_dgrad(50, 3);
  for (Eigen::Index i = 0; i < 50; ++i) {
    dL_dF[i] = nd(rng);
    for (int k = 0; k < 3; ++k) dL_dgrad(i, k) = nd(rng);
  }
  const std::vector<int> which = {placed->param_index("z1"), placed->param_index("transform.angle"), placed->param_index("z3")};
  Eigen::VectorXd fast = Eigen::VectorXd::Zero(3), jets = Eigen::VectorXd::Zero(3);
  placed->vjp(p, dL_dF, dL_dgrad, nullptr, &fast, which);
  placed->Sdf::vjp(p, dL_dF, dL_dgrad, nullptr, &jets, which);
  EXPECT_LT((fast - jets).cwiseAbs().maxCoeff(), 1e-10 * (1 + jets.cwiseAbs().maxCoeff())) << fast.transpose() << "\n"
                                                                                           << jets.transpose();
  EXPECT_GT(jets.cwiseAbs().minCoeff(), 1e-6);
}

TEST(DeepSdfShape, ReadsFromTomlAndWritesItsCode) {
  const std::string file = family_file().string();
  const toml::table t = parse_toml(fmt::format("[surface]\ntype = \"deepsdf\"\nfamily = \"{}\"\nstart = \"sphere\"\nbound = 3.0\n", file), "s.toml");
  const SdfPtr s = parse_surface(TomlReader(*t["surface"].as_table(), "s.toml", "surface"));
  EXPECT_EQ(s->type(), "deepsdf");
  ASSERT_EQ(s->num_params(), 4);
  EXPECT_EQ(s->params()[2].name, "z2");
  EXPECT_EQ(s->params()[2].upper, 3.0);
  const DeepSdfFamily fam = DeepSdfFamily::load(family_file());
  EXPECT_EQ(s->param_values(), fam.code_of("sphere"));
  // to_toml round trip: the same values at the same points.
  toml::table again;
  again.insert("surface", s->to_toml());
  const SdfPtr s2 = parse_surface(TomlReader(*again["surface"].as_table(), "again", "surface"));
  EXPECT_EQ(s2->param_values(), s->param_values());
  const auto error_of = [&](const std::string& body) {
    try {
      const toml::table bad = parse_toml("[surface]\ntype = \"deepsdf\"\n" + body, "bad.toml");
      parse_surface(TomlReader(*bad["surface"].as_table(), "bad.toml", "surface"));
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(error_of(fmt::format("family = \"{}\"\nstart = \"cone\"\n", file)).find("no training shape 'cone' (2 shapes: sphere, box)"),
            std::string::npos);
  EXPECT_NE(error_of(fmt::format("family = \"{}\"\ncode = [0.1, 0.2]\n", file)).find("code: 2 entries, the family's codes have 4"),
            std::string::npos);
  EXPECT_NE(error_of(fmt::format("family = \"{}\"\ncode = [0, 0, 0, 9]\nbound = 1.0\n", file)).find("z3 = 9 is outside [-1, 1]"),
            std::string::npos);
  EXPECT_NE(error_of(fmt::format("family = \"{}\"\n", file)).find("give exactly one of start"), std::string::npos);
  EXPECT_NE(error_of("family = \"/nonexistent.h5\"\nstart = \"box\"\n").find("surface.family: no such file: /nonexistent.h5"),
            std::string::npos);
}

}  // namespace
}  // namespace surfsup::sdf
