// Neural SDFs (SIREN): the batched GEMM path against central differences and against the
// per-point Jet path, outside the network's box too; float kernels; files (round trip and bad
// ones named); the TOML node inside a transform and a union.
#include <filesystem>

#include <gtest/gtest.h>
#include <unistd.h>

#include <fmt/format.h>

#include "core/error.h"
#include "core/toml_reader.h"
#include "io/hdf5.h"
#include "sdf/neural_sdf.h"
#include "sdf/surface_toml.h"
#include "sdf/transform.h"
#include "sdf_checks.h"

namespace surfsup::sdf {
namespace {
namespace fs = std::filesystem;

// A small random SIREN in a box of half-width 0.3 m around (0.5, 0.5, 0.4). first_omega 10 keeps
// the function smooth on the finite-difference stencils' scale.
NeuralSdf small_net(std::uint64_t seed = 3) {
  SirenNetwork n = SirenNetwork::random(16, 2, seed, 10.0, 10.0);
  n.centre = Eigen::Vector3d(0.5, 0.5, 0.4);
  n.scale = 0.3;
  NeuralSdf f(std::move(n));
  f.set_float_kernels(false);  // double, for the comparisons with finite differences and Jets
  return f;
}

fs::path temp(const std::string& name) { return fs::temp_directory_path() / fmt::format("surfsup_neural_{}_{}.h5", name, ::getpid()); }

TEST(NeuralSdf, DerivativesMatchFiniteDifferencesInsideAndOutsideItsBox) {
  const NeuralSdf f = small_net();
  testing::expect_derivatives_match_fd(f, testing::random_points(40, {0.25, 0.25, 0.15}, {0.75, 0.75, 0.65}, 1));
  // Outside the box (0.2..0.8 x 0.2..0.8 x 0.1..0.7): F(q) + |p - q|.
  testing::expect_derivatives_match_fd(f, testing::random_points(40, {-0.3, -0.3, -0.4}, {1.3, 1.3, 1.2}, 2));
}

TEST(NeuralSdf, BatchedGemmsEqualThePerPointJets) {
  const NeuralSdf f = small_net();
  const Points p = testing::random_points(700, {0.0, 0.0, 0.0}, {1.0, 1.0, 0.9}, 4);  // several blocks
  const Points u = testing::random_points(700, {-1, -1, -1}, {1, 1, 1}, 5);
  Eigen::VectorXd F, Fj;
  Points G, Gj, Hu, Huj;
  f.values_and_gradients(p, F, G);
  f.Sdf::values_and_gradients(p, Fj, Gj);  // the base class: a Jet3 per point
  f.hessian_times(p, u, Hu);
  f.Sdf::hessian_times(p, u, Huj);  // a Jet13 per point
  for (Eigen::Index i = 0; i < p.rows(); ++i) {
    EXPECT_NEAR(F[i], Fj[i], 1e-12) << i;
    for (int k = 0; k < 3; ++k) {
      EXPECT_NEAR(G(i, k), Gj(i, k), 1e-10) << i;
      EXPECT_NEAR(Hu(i, k), Huj(i, k), 1e-8 * (1 + std::abs(Huj(i, k)))) << i;
    }
  }
  Eigen::VectorXd F1;
  f.values(p, F1);
  EXPECT_EQ(F1, F);
  // Float kernels (the default): the same to float precision.
  NeuralSdf g = small_net();
  g.set_float_kernels(true);
  EXPECT_TRUE(NeuralSdf(SirenNetwork::random(4, 1, 1)).float_kernels());
  Eigen::VectorXd Ff;
  Points Gf;
  g.values_and_gradients(p, Ff, Gf);
  EXPECT_LT((Ff - F).cwiseAbs().maxCoeff(), 1e-5);
  EXPECT_LT((Gf - G).cwiseAbs().maxCoeff(), 1e-4 * G.cwiseAbs().maxCoeff());
}

TEST(NeuralSdf, FilesRoundTripAndBadOnesAreNamed) {
  NeuralSdf f = small_net(8);
  const fs::path file = temp("ok");
  f.save(file);
  const auto g = NeuralSdf::load(file);
  g->set_float_kernels(false);
  const Points p = testing::random_points(50, {0, 0, 0}, {1, 1, 1}, 9);
  Eigen::VectorXd a, b;
  f.values(p, a);
  g->values(p, b);
  EXPECT_EQ(a, b);
  EXPECT_EQ(g->network().width(), 16);
  EXPECT_EQ(g->network().depth(), 2);

  const auto error_of = [](const fs::path& path) {
    try {
      NeuralSdf::load(path);
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(error_of(temp("missing")).find("missing"), std::string::npos);
  // Another schema.
  const fs::path other = temp("other");
  {
    io::H5File h = io::H5File::create(other, "surfsup.grid_sdf", 1);
    h.commit();
  }
  EXPECT_NE(error_of(other).find("surfsup.grid_sdf"), std::string::npos) << error_of(other);
  // A layer of the wrong shape, and a NaN weight.
  const auto write = [&](const fs::path& path, int bad_layer, bool nan) {
    io::H5File h = io::H5File::create(path, NeuralSdf::kSchema, NeuralSdf::kSchemaVersion);
    const SirenNetwork& n = f.network();
    h.set_attr("width", n.width());
    h.set_attr("depth", n.depth());
    h.set_attr("first_omega", n.first_omega);
    h.set_attr("hidden_omega", n.hidden_omega);
    h.set_attr("scale", n.scale);
    h.set_attr("centre", std::vector<double>{0.5, 0.5, 0.4});
    for (std::size_t l = 0; l < n.W.size(); ++l) {
      io::Group gr = h.create_group(fmt::format("layer_{}", l + 1));
      Eigen::MatrixXd W = n.W[l];
      if (static_cast<int>(l) + 1 == bad_layer) W = Eigen::MatrixXd::Zero(W.rows(), W.cols() + 1);
      if (nan && l == 1) W(0, 0) = std::numeric_limits<double>::quiet_NaN();
      gr.write("W", W);
      gr.write("b", n.b[l]);
    }
    h.commit();
  };
  const fs::path shape = temp("shape"), nan = temp("nan");
  write(shape, 2, false);
  write(nan, 0, true);
  EXPECT_NE(error_of(shape).find("layer_2 W is 16 x 17, expected 16 x 16"), std::string::npos) << error_of(shape);
  EXPECT_NE(error_of(shape).find(shape.string()), std::string::npos) << error_of(shape);
  EXPECT_NE(error_of(nan).find("layer_2 holds a non-finite weight"), std::string::npos) << error_of(nan);
  for (const auto& x : {file, other, shape, nan}) fs::remove(x);
}

TEST(NeuralSdf, TomlNodeComposesWithTransformsAndCsg) {
  NeuralSdf f = small_net(11);
  const fs::path file = temp("toml");
  f.save(file);
  const std::string text = fmt::format(R"([surface]
type = "union"
children = [
  {{ type = "neural", file = "{}", transform = {{ translate = [0.1, 0.0, 0.0] }} }},
  {{ type = "sphere", radius = 0.05, transform = {{ translate = [2.0, 2.0, 2.0] }} }},
]
)",
                                       file.string());
  toml::table doc = parse_toml(text, "n.toml");
  const SdfPtr s = parse_surface(TomlReader(doc, "n.toml", "").sub("surface"));
  Points p = testing::random_points(30, {0.3, 0.3, 0.2}, {0.7, 0.7, 0.6}, 12);
  Points shifted = p;
  shifted.col(0).array() -= 0.1;
  Eigen::VectorXd a, b;
  s->values(p, a);
  f.values(shifted, b);
  // The file's network runs float kernels (the default), f here double.
  for (Eigen::Index i = 0; i < p.rows(); ++i) EXPECT_NEAR(a[i], std::min(b[i], (p.row(i) - Eigen::RowVector3d(2, 2, 2)).norm() - 0.05), 1e-5);
  EXPECT_NE(surface_to_toml(*s).find("neural"), std::string::npos) << surface_to_toml(*s);
  EXPECT_NE(surface_to_toml(*s).find(file.string()), std::string::npos) << surface_to_toml(*s);
  // A missing file is an error at the key.
  toml::table bad = parse_toml("[surface]\ntype = \"neural\"\nfile = \"/nonexistent/x.h5\"\n", "b.toml");
  try {
    parse_surface(TomlReader(bad, "b.toml", "").sub("surface"));
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("b.toml:3:"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("surface.file"), std::string::npos) << e.what();
  }
  fs::remove(file);
}

TEST(NeuralSdf, InsideATransformItRunsBatchedWithTheSameValues) {
  const auto n = std::make_shared<NeuralSdf>(small_net(13));  // double kernels
  const Transform t(n, Eigen::Vector3d(0.1, -0.05, 0.2), Eigen::Vector3d(1, 2, 3), 0.7, 1.3);
  const Points p = testing::random_points(300, {-0.3, -0.3, -0.2}, {1.2, 1.2, 1.2}, 14);
  const Points u = testing::random_points(300, {-1, -1, -1}, {1, 1, 1}, 15);
  Eigen::VectorXd F, Fj, dFdummy;
  Points G, Gj, Hu, Huj;
  t.values_and_gradients(p, F, G);          // the child's GEMMs
  t.Sdf::values_and_gradients(p, Fj, Gj);   // a Jet per point through the transform
  t.hessian_times(p, u, Hu);
  t.Sdf::hessian_times(p, u, Huj);
  EXPECT_LT((F - Fj).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((G - Gj).cwiseAbs().maxCoeff(), 1e-10);
  EXPECT_LT((Hu - Huj).cwiseAbs().maxCoeff(), 1e-8 * (1 + Huj.cwiseAbs().maxCoeff()));
  // vjp without theta: dL_dF grad F + H dL_dgrad, added.
  const Eigen::VectorXd w = Eigen::VectorXd::LinSpaced(300, -1, 1);
  Points dp = Points::Ones(300, 3), dpj = Points::Ones(300, 3);
  t.vjp(p, w, u, &dp, nullptr);
  t.Sdf::vjp(p, w, u, &dpj, nullptr);
  EXPECT_LT((dp - dpj).cwiseAbs().maxCoeff(), 1e-8 * (1 + dpj.cwiseAbs().maxCoeff()));
  // dL_dgrad = 0 (the first-order path, no Hessian products): dL_dF grad F, added, through the
  // transform and in the network itself, against a Jet per point.
  const Points zero = Points::Zero(300, 3);
  Points dp0 = Points::Ones(300, 3), dn0 = Points::Ones(300, 3);
  t.vjp(p, w, zero, &dp0, nullptr);
  n->vjp(p, w, zero, &dn0, nullptr);
  Eigen::VectorXd Fn;
  Points Gn;
  n->Sdf::values_and_gradients(p, Fn, Gn);
  EXPECT_LT((dp0.array() - 1 - Gj.array().colwise() * w.array()).abs().maxCoeff(), 1e-10);
  EXPECT_LT((dn0.array() - 1 - Gn.array().colwise() * w.array()).abs().maxCoeff(), 1e-10);
  testing::expect_derivatives_match_fd(t, testing::random_points(30, {0.2, 0.2, 0.3}, {0.8, 0.8, 0.9}, 16));
}

}  // namespace
}  // namespace surfsup::sdf
