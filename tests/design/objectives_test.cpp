// Trajectory objectives: gradients against central finite differences (double), values against
// closed forms, frame resolution; the design space's scaling.
#include <random>

#include <gtest/gtest.h>

#include "ad/gradcheck.h"
#include "core/error.h"
#include "core/toml_reader.h"
#include "design/design_space.h"
#include "design/objectives.h"
#include "design/optimizers.h"
#include "tests/design/problem_text.h"

namespace surfsup::design {
namespace {

TermSpec term(const std::string& toml_text) {
  const toml::table t = parse_toml(toml_text, "term.toml");
  TermSpec s;
  s.type = t["type"].value_or(std::string());
  s.table = t;
  s.file = "term.toml";
  s.path = "term";
  return s;
}

Positions cloud(int n, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Positions x(n, 3);
  for (int i = 0; i < n; ++i) x.row(i) << u(rng), u(rng), 0.12 * u(rng);
  return x;
}

void expect_gradient_matches_fd(const FrameTerm& t, const Positions& X) {
  const auto f = [&](const Eigen::VectorXd& v) {
    Positions P = Eigen::Map<const Positions>(v.data(), X.rows(), 3);
    return Eigen::VectorXd::Constant(1, t.eval(P, nullptr));
  };
  const auto vjp = [&](const Eigen::VectorXd& v, const Eigen::VectorXd& w) {
    Positions P = Eigen::Map<const Positions>(v.data(), X.rows(), 3);
    Positions g;
    t.eval(P, &g);
    return Eigen::VectorXd(Eigen::Map<const Eigen::VectorXd>(g.data(), g.size()) * w[0]);
  };
  const Eigen::VectorXd x = Eigen::Map<const Eigen::VectorXd>(X.data(), X.size());
  ad::GradcheckOptions o;
  o.rel_step = 1e-5;
  const ad::GradcheckReport r = ad::check_vjp_against_fd(f, vjp, x, o);
  EXPECT_GT(r.num_compared, 0);
  EXPECT_LT(r.max_rel_error, 1e-6) << t.type() << " worst at " << r.where << ": " << r.vjp_value << " vs fd " << r.fd_value;
}

TEST(Objectives, GaussianValueAndGradient) {
  const auto t = make_frame_term(term("type = 'gaussian'\nmean = [0.5, 0.4, 0.1]\nsigma = [0.1, 0.2, 0.05]"));
  Positions X(1, 3);
  X << 0.6, 0.4, 0.1;
  // log N = -0.5 * (1)^2 - log(0.1 * 0.2 * 0.05) - 1.5 log(2 pi)
  EXPECT_NEAR(t->eval(X, nullptr), -0.5 - std::log(0.001) - 1.5 * std::log(2 * M_PI), 1e-12);
  expect_gradient_matches_fd(*t, cloud(20, 1));
}

TEST(Objectives, GroundGaussianRewardsLandingNearTheTarget) {
  const auto t = make_frame_term(term("type = 'ground_gaussian'\nmean = [0.5, 0.5]\nsigma = 0.1\nband = 0.05\nsoftness = 0.01"));
  Positions landed(1, 3), far(1, 3), air(1, 3);
  landed << 0.5, 0.5, 0.0;
  far << 0.9, 0.5, 0.0;
  air << 0.5, 0.5, 0.5;
  EXPECT_GT(t->eval(landed, nullptr), t->eval(far, nullptr));
  EXPECT_GT(t->eval(landed, nullptr), t->eval(air, nullptr));
  // In the air the value is the miss value l(3 sigma); 0.3 from the target, it is about the same.
  EXPECT_NEAR(t->eval(air, nullptr), -4.5 - std::log(2 * M_PI * 0.01), 1e-9);
  Positions at3(1, 3);
  at3 << 0.8, 0.5, 0.0;
  EXPECT_NEAR(t->eval(at3, nullptr), t->eval(air, nullptr), 1e-6);
  expect_gradient_matches_fd(*t, cloud(30, 2));
}

TEST(Objectives, BoxFraction) {
  const auto t = make_frame_term(term("type = 'box_fraction'\nmin = [0.2, 0.2, -1]\nmax = [0.8, 0.8, 1]\nsoftness = 0.001"));
  Positions X(4, 3);
  X << 0.5, 0.5, 0, 0.1, 0.5, 0, 0.5, 0.9, 0, 0.7, 0.3, 0.5;
  EXPECT_NEAR(t->eval(X, nullptr), 0.5, 1e-9);
  const auto smooth = make_frame_term(term("type = 'box_fraction'\nmin = [0.2, 0.2, 0.0]\nmax = [0.8, 0.8, 0.1]\nsoftness = 0.05"));
  expect_gradient_matches_fd(*smooth, cloud(25, 3));
}

TEST(Objectives, UnknownTermType) {
  try {
    make_frame_term(term("type = 'gaussain'"));
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("unknown term type 'gaussain'"), std::string::npos) << e.what();
  }
}

TEST(Objectives, TrajectoryWeightsAndFrames) {
  std::vector<TermSpec> specs{term("type = 'gaussian'\nmean = [0.5, 0.5, 0.0]\nsigma = 0.2\nframes = [1, -1]"),
                              term("type = 'box_fraction'\nmin = [0, 0, 0]\nmax = [0.5, 1, 1]\nsoftness = 0.05\nweight = 3.0")};
  specs[1].weight = 3.0;
  specs[0].frames = {1, -1};
  specs[1].frames = {-1};
  const TrajectoryObjective J(specs, 4);
  EXPECT_EQ(J.frames(), (std::vector<int>{1, 4}));
  std::vector<Positions> frames;
  for (int t = 0; t <= 4; ++t) frames.push_back(cloud(10, 10 + t));
  const auto g = make_frame_term(specs[0]);
  const auto b = make_frame_term(specs[1]);
  const double expected = 0.5 * (g->eval(frames[1], nullptr) + g->eval(frames[4], nullptr)) + 3.0 * b->eval(frames[4], nullptr);
  std::vector<Positions> dJ;
  EXPECT_NEAR(J.eval(frames, &dJ), expected, 1e-12);
  ASSERT_EQ(dJ.size(), 5u);
  EXPECT_EQ(dJ[0].cwiseAbs().maxCoeff(), 0.0);
  EXPECT_GT(dJ[4].cwiseAbs().maxCoeff(), 0.0);
  EXPECT_THROW(resolve_frames({5}, 4), Error);
  EXPECT_THROW(resolve_frames({4, -1}, 4), Error);
  EXPECT_EQ(resolve_frames({-5, 2}, 4), (std::vector<int>{0, 2}));
}

TEST(DesignSpace, ScalingAndLinearConstraints) {
  const Problem p = load_problem_text(test::base_problem(), "p.toml");
  const DesignSpace s(p.design);
  EXPECT_EQ(s.dim(), 2);
  const Eigen::VectorXd theta = p.start();
  const Eigen::VectorXd x = s.to_x(theta);
  EXPECT_NEAR(x[0], 1.2, 1e-12);  // r1 / 0.1
  EXPECT_NEAR(x[1], 0.05, 1e-12);
  EXPECT_TRUE(s.to_theta(x).isApprox(theta));
  const Eigen::MatrixXd A = s.linear_A_x();
  EXPECT_NEAR(A(0, 0), 0.1, 1e-12);
  EXPECT_NEAR(A(0, 1), -1.0, 1e-12);
  EXPECT_NEAR((A * x)[0], theta[0] - theta[1], 1e-12);
  EXPECT_EQ(s.violation(theta), 0.0);
  EXPECT_NEAR(s.violation(Eigen::Vector2d(0.1, 0.09)), 0.01, 1e-12);
  auto surf = p.design.make_surface();
  s.apply(Eigen::Vector2d(0.2, 0.1), *surf);
  EXPECT_DOUBLE_EQ(surf->param_values()[surf->param_index("r1")], 0.2);
  EXPECT_THROW(s.apply(Eigen::Vector2d(0.1, 0.15), *surf), Error);  // r2 > r1 is not a funnel
}

}  // namespace
}  // namespace surfsup::design
