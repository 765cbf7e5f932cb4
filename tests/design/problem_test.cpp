// Problem-file validation: one test per error class, each asserting that the message names the
// file, the culprit key and the reason.
#include <gtest/gtest.h>

#include "core/error.h"
#include "design/optimizers.h"
#include "design/problem.h"
#include "design/objectives.h"
#include "model/model.h"
#include "sph/trajectory.h"
#include <unistd.h>
#include "tests/design/problem_text.h"
#include "tests/sdf/tiny_deep_sdf_family.h"

namespace surfsup::design {
namespace {

using test::base_problem;
using test::edit;

// The message of the Error load_problem_text throws (fails the test if none).
std::string error_of(const std::string& text) {
  try {
    load_problem_text(text, "p.toml");
  } catch (const Error& e) {
    return e.what();
  }
  ADD_FAILURE() << "no error";
  return "";
}

#define EXPECT_HAS(msg, part) EXPECT_NE(std::string(msg).find(part), std::string::npos) << (msg)

TEST(Problem, ValidFileParses) {
  const Problem p = load_problem_text(base_problem(), "p.toml");
  EXPECT_EQ(p.name, "toy");
  EXPECT_EQ(p.seed, 3);
  ASSERT_EQ(p.design.parameters.size(), 2u);
  EXPECT_EQ(p.design.parameters[0].name, "r1");
  EXPECT_DOUBLE_EQ(p.design.parameters[0].scale, 0.1);
  EXPECT_DOUBLE_EQ(p.design.parameters[1].value, 0.05);  // from the surface
  ASSERT_EQ(p.design.linear.size(), 1u);
  EXPECT_DOUBLE_EQ(p.design.linear[0].a[0], 1.0);
  EXPECT_DOUBLE_EQ(p.design.linear[0].a[1], -1.0);
  EXPECT_DOUBLE_EQ(p.design.linear[0].lower, 0.02);
  EXPECT_EQ(p.scene.steps, 10);
  EXPECT_EQ(p.output.dir, std::filesystem::path("results/toy"));
  EXPECT_EQ(p.objective.sense, Sense::kMaximize);
}

TEST(Problem, UnknownKeyNamesKeyAndLine) {
  const std::string m = error_of(edit(base_problem(), "steps = 10", "steps = 10\nstepz = 3"));
  EXPECT_HAS(m, "p.toml:11:");
  EXPECT_HAS(m, "unknown key 'stepz'");
  EXPECT_HAS(m, "scene");
}

TEST(Problem, WrongTypeNamesKey) {
  const std::string m = error_of(edit(base_problem(), "steps = 10", "steps = \"ten\""));
  EXPECT_HAS(m, "p.toml:10:");
  EXPECT_HAS(m, "scene.steps");
  EXPECT_HAS(m, "expected an integer");
}

TEST(Problem, MissingKeyNamesIt) {
  const std::string m = error_of(edit(base_problem(), "upper = 0.2\n", "\n"));
  EXPECT_HAS(m, "design.parameters[1]");
  EXPECT_HAS(m, "missing key 'upper'");
}

TEST(Problem, LowerAboveUpper) {
  const std::string m = error_of(edit(base_problem(), "lower = 0.02\nupper = 0.2", "lower = 0.2\nupper = 0.02"));
  EXPECT_HAS(m, "design.parameters[1].lower");
  EXPECT_HAS(m, "greater than upper bound");
}

TEST(Problem, InfeasibleStartOutsideBounds) {
  const std::string m = error_of(edit(base_problem(), "value = 0.12", "value = 0.3"));
  EXPECT_HAS(m, "p.toml:24:");
  EXPECT_HAS(m, "design.parameters[0].value");
  EXPECT_HAS(m, "infeasible start");
}

TEST(Problem, InfeasibleStartViolatesLinearConstraint) {
  const std::string m = error_of(edit(base_problem(), "r1 - r2 >= 0.02", "r1 - r2 >= 0.1"));
  EXPECT_HAS(m, "design.linear[0]");
  EXPECT_HAS(m, "infeasible start");
  EXPECT_HAS(m, "r1 - r2 >= 0.1");
}

TEST(Problem, InfeasibleStartBreaksShapeConstraint) {
  // r2 = 0.13 > r1 = 0.12 is within the bounds but not a funnel.
  const std::string m = error_of(edit(edit(base_problem(), "r1 - r2 >= 0.02", "r1 + r2 >= 0.02"), "lower = 0.02\n",
                                      "value = 0.13\nlower = 0.02\n"));
  EXPECT_HAS(m, "design.parameters");
  EXPECT_HAS(m, "infeasible start");
  EXPECT_HAS(m, "r2");
}

TEST(Problem, BoundsBeyondTheShapesRange) {
  const std::string m = error_of(edit(base_problem(), "lower = 0.02", "lower = -0.5"));
  EXPECT_HAS(m, "design.parameters[1].lower");
  EXPECT_HAS(m, "allowed range");
}

TEST(Problem, UnknownDesignParameterListsTheSurfaces) {
  const std::string m = error_of(edit(base_problem(), "name = \"r2\"", "name = \"r3\""));
  EXPECT_HAS(m, "design.parameters[1].name");
  EXPECT_HAS(m, "no parameter 'r3'");
  EXPECT_HAS(m, "r1");
}

TEST(Problem, ParameterPatternNamesEveryMatchingParameter) {
  // "r*" stands for r1 and r2, in the surface's order, each at its start value with the bounds given.
  std::string text = edit(base_problem(), "name = \"r1\"\nvalue = 0.12\nlower = 0.06\nupper = 0.28\nscale = 0.1\n",
                          "name = \"r*\"\nlower = 0.02\nupper = 0.28\n");
  text = edit(text, "[[design.parameters]]\nname = \"r2\"\nlower = 0.02\nupper = 0.2\n", "");
  const Problem p = load_problem_text(text, "p.toml");
  ASSERT_EQ(p.design.parameters.size(), 2u);
  EXPECT_EQ(p.design.parameters[0].name, "r1");
  EXPECT_EQ(p.design.parameters[1].name, "r2");
  EXPECT_DOUBLE_EQ(p.design.parameters[0].value, 0.12);
  EXPECT_DOUBLE_EQ(p.design.parameters[1].value, 0.05);
  EXPECT_DOUBLE_EQ(p.design.parameters[1].upper, 0.28);
  // A pattern takes no single value; one matching nothing lists the surface's parameters; without
  // bounds it takes the shape's own range, which for r1 is open above.
  EXPECT_HAS(error_of(edit(text, "name = \"r*\"\n", "name = \"r*\"\nvalue = 0.1\n")), "each keeps its start value");
  const std::string none = error_of(edit(text, "name = \"r*\"", "name = \"q*\""));
  EXPECT_HAS(none, "no parameter matching 'q*'");
  EXPECT_HAS(none, "r1");
  const Problem own = load_problem_text(edit(text, "lower = 0.02\nupper = 0.28\n", ""), "p.toml");
  EXPECT_LT(own.design.parameters[0].lower, 0.02);
  EXPECT_GT(own.design.parameters[0].upper, 0.28);
  EXPECT_HAS(error_of(edit(text, "name = \"r*\"\nlower = 0.02\nupper = 0.28\n", "name = \"*\"\nlower = 0.02\n")),
             "bound of its own: give one");
  // A parameter named by a pattern and again by name is listed twice.
  const std::string twice = error_of(edit(text, "[objective]", "[[design.parameters]]\nname = \"r2\"\nlower = 0.02\nupper = 0.2\n\n[objective]"));
  EXPECT_HAS(twice, "listed twice");
}

TEST(Problem, PriorIsAGaussianLogDensityInTheProblemsSense) {
  const std::string prior = "[objective]\nsense = \"maximize\"\n[objective.prior]\nsigma = 0.1\nmean = 0.02\nweight = 2.0\nparameters = \"r2\"\n";
  const Problem p = load_problem_text(edit(base_problem(), "[objective]\nsense = \"maximize\"\n", prior), "p.toml");
  ASSERT_TRUE(p.objective.prior.has_value());
  ASSERT_EQ(p.objective.prior->indices, std::vector<int>{1});
  const Eigen::Vector2d theta(0.12, 0.05);
  // -2 (0.05 - 0.02)^2 / (2 0.01) = -0.09; r1 is not in it.
  Eigen::VectorXd g = Eigen::VectorXd::Ones(2);
  EXPECT_NEAR(p.objective.prior_term(theta, &g), -0.09, 1e-15);
  for (int i = 0; i < 2; ++i) {  // the gradient is added, and matches central differences
    Eigen::VectorXd a = theta, b = theta;
    a[i] += 1e-6;
    b[i] -= 1e-6;
    const double fd = (p.objective.prior_term(a, nullptr) - p.objective.prior_term(b, nullptr)) / 2e-6;
    EXPECT_NEAR(g[i] - 1.0, fd, 1e-8) << i;
  }
  // Minimising, the prior is a penalty: the same magnitude, the other sign.
  const Problem q = load_problem_text(edit(base_problem(), "[objective]\nsense = \"maximize\"\n",
                                           edit(prior, "maximize", "minimize")), "p.toml");
  EXPECT_NEAR(q.objective.prior_term(theta, nullptr), 0.09, 1e-15);
  // Without a prior the term is 0.
  EXPECT_EQ(load_problem_text(base_problem(), "p.toml").objective.prior_term(theta, nullptr), 0.0);
}

// A DeepSDF design: the code's entries by pattern, a prior whose sigma is the family's code spread,
// and a sweep whose starts are training shapes by name.
TEST(Problem, DeepSdfDesignTakesItsPriorAndItsStartsFromTheFamily) {
  const std::string family = sdf::test::tiny_deep_sdf_family("surfsup_design_problem_test").string();
  std::string text = edit(base_problem(),
                          "surface = { type = \"funnel\", R = 0.3, H = 0.2, r1 = 0.12, r2 = 0.05, transform = { translate = [0.5, 0.5, 0.3] } }\n"
                          "linear = [\"r1 - r2 >= 0.02\"]",
                          "surface = { type = \"deepsdf\", family = \"" + family +
                              "\", start = \"box\", bound = 2.0, transform = { translate = [0.5, 0.5, 0.3] } }");
  const auto params_at = text.find("[[design.parameters]]");
  const auto objective_at = text.find("[objective]");
  text = text.substr(0, params_at) + "[[design.parameters]]\nname = \"z*\"\n\n" + text.substr(objective_at);
  text = edit(text, "[objective]\nsense = \"maximize\"\n", "[objective]\nsense = \"maximize\"\n[objective.prior]\nsigma = \"family\"\n");
  const std::string sweep = "\n[sweep]\nmethod = \"list\"\ndesigns = [\"sphere\", \"box\"]\n";
  const Problem p = load_problem_text(text + sweep, "p.toml");
  ASSERT_EQ(p.design.parameters.size(), 4u);
  EXPECT_EQ(p.design.parameters[0].name, "z0");
  EXPECT_DOUBLE_EQ(p.design.parameters[3].upper, 2.0);
  const sdf::DeepSdfFamily fam = sdf::DeepSdfFamily::load(family);
  ASSERT_TRUE(p.objective.prior.has_value());
  EXPECT_EQ(p.objective.prior->sigma, fam.code_sigma);
  EXPECT_EQ(p.objective.prior->indices, (std::vector<int>{0, 1, 2, 3}));
  ASSERT_TRUE(p.sweep.has_value());
  ASSERT_EQ(p.sweep->designs.size(), 2u);
  EXPECT_EQ(p.sweep->designs[0], fam.code_of("sphere"));
  EXPECT_EQ(p.sweep->designs[1], fam.code_of("box"));
  EXPECT_EQ(p.start(), fam.code_of("box"));
  // An unknown shape is an error at the sweep's designs that names the family's shapes.
  const std::string m = error_of(text + edit(sweep, "\"sphere\"", "\"stool\""));
  EXPECT_HAS(m, "sweep.designs");
  EXPECT_HAS(m, "stool");
  EXPECT_HAS(m, "sphere");
  // A shape name without a deepsdf surface.
  EXPECT_HAS(error_of(base_problem() + sweep), "needs exactly one deepsdf surface");
}

TEST(Problem, PriorErrorsNameTheKey) {
  const auto with = [](const std::string& keys) {
    return error_of(edit(base_problem(), "[objective]\nsense = \"maximize\"\n",
                         "[objective]\nsense = \"maximize\"\n[objective.prior]\n" + keys));
  };
  const std::string family = with("sigma = \"family\"\n");
  EXPECT_HAS(family, "objective.prior.sigma");
  EXPECT_HAS(family, "exactly one deepsdf surface");
  EXPECT_HAS(with("sigma = \"wide\"\n"), "unknown sigma 'wide'");
  EXPECT_HAS(with("sigma = -1.0\n"), "must be positive");
  EXPECT_HAS(with("weight = 1.0\n"), "missing key: sigma");
  const std::string none = with("sigma = 0.1\nparameters = \"z*\"\n");
  EXPECT_HAS(none, "objective.prior.parameters");
  EXPECT_HAS(none, "the design parameters: r1, r2");
  EXPECT_HAS(with("sigma = 0.1\nscale = 2\n"), "unknown key 'scale'");
}

TEST(Problem, MalformedLinearConstraint) {
  const std::string m = error_of(edit(base_problem(), "r1 - r2 >= 0.02", "r1 - rr >= 0.02"));
  EXPECT_HAS(m, "design.linear[0]");
  EXPECT_HAS(m, "'rr' is not a free parameter");
}

TEST(Problem, UnknownObjectiveTermKey) {
  const std::string m = error_of(edit(base_problem(), "sigma = 0.1", "sigma = 0.1\nsigmaa = 2"));
  EXPECT_HAS(m, "objective.terms[0]");
  EXPECT_HAS(m, "unknown key 'sigmaa'");
}

TEST(Problem, FrameOutsideTheRollout) {
  const std::string m = error_of(edit(base_problem(), "frames = [-1]", "frames = [11]"));
  EXPECT_HAS(m, "objective.terms[0].frames");
  EXPECT_HAS(m, "outside the rollout");
}

TEST(Problem, UnknownBackend) {
  const std::string m = error_of(base_problem("backend = \"scipy\"\n"));
  EXPECT_HAS(m, "optimizer.backend");
  EXPECT_HAS(m, "unknown backend 'scipy'");
}

TEST(Problem, UnknownNloptAlgorithm) {
  const std::string m = error_of(base_problem("backend = \"nlopt\"\nalgorithm = \"LD_FOO\"\n"));
  EXPECT_HAS(m, "p.toml:");
  EXPECT_HAS(m, "optimizer.algorithm");
  EXPECT_HAS(m, "LD_FOO");
}

TEST(Problem, BoundsOnlyAlgorithmWithConstraints) {
  const std::string m = error_of(base_problem("backend = \"nlopt\"\nalgorithm = \"LD_LBFGS\"\n"));
  EXPECT_HAS(m, "optimizer.algorithm");
  EXPECT_HAS(m, "bounds only");
}

TEST(Problem, UnknownNloptOption) {
  const std::string m =
      error_of(base_problem("backend = \"nlopt\"\nalgorithm = \"LD_MMA\"\n[optimizer.options]\nxtol_rell = 1e-3\n"));
  EXPECT_HAS(m, "optimizer.options.xtol_rell");
  EXPECT_HAS(m, "no option");
}

TEST(Problem, UnknownIpoptOptionAndWrongType) {
  std::string m = error_of(base_problem("backend = \"ipopt\"\n[optimizer.options]\nmax_itr = 5\n"));
  EXPECT_HAS(m, "optimizer.options.max_itr");
  EXPECT_HAS(m, "Ipopt has no option");
  m = error_of(base_problem("backend = \"ipopt\"\n[optimizer.options]\nmax_iter = 2.5\n"));
  EXPECT_HAS(m, "optimizer.options.max_iter");
  EXPECT_HAS(m, "expects an integer");
  m = error_of(base_problem("backend = \"ipopt\"\n[optimizer.options]\nmu_strategy = \"fast\"\n"));
  EXPECT_HAS(m, "mu_strategy");
  EXPECT_HAS(m, "listed values");
}

TEST(Problem, UnknownCeresOption) {
  const std::string m = error_of(base_problem("backend = \"ceres\"\n[optimizer.options]\nmax_iteration = 5\n"));
  EXPECT_HAS(m, "optimizer.options.max_iteration");
  EXPECT_HAS(m, "Ceres has no option");
}

TEST(Problem, ValidBackendOptionsAccepted) {
  EXPECT_NO_THROW(load_problem_text(
      base_problem("backend = \"ipopt\"\n[optimizer.options]\nmax_iter = 5\nmu_strategy = \"adaptive\"\n"), "p.toml"));
  EXPECT_NO_THROW(load_problem_text(base_problem("backend = \"ceres\"\n[optimizer.options]\nmax_iterations = 5\n"), "p.toml"));
  EXPECT_NO_THROW(load_problem_text(
      base_problem("backend = \"nlopt\"\nalgorithm = \"LD_CCSAQ\"\n[optimizer.options]\ninner_maxeval = 3\n"), "p.toml"));
}

TEST(Problem, ModelMismatch) {
  const Problem p = load_problem_text(base_problem(), "p.toml");
  model::ModelConfig c;
  c.features.container_lo = Eigen::Vector3d::Zero();
  c.features.container_hi = Eigen::Vector3d::Ones();
  c.gnn = model::GnnConfig::small(model::FeatureBuilder(c.features).node_dim());
  EXPECT_NO_THROW(check_against_model(p, c));
  const auto msg = [&](const model::ModelConfig& cc) {
    try {
      check_against_model(p, cc);
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  model::ModelConfig r = c;
  r.particle_radius = 0.02;
  EXPECT_HAS(msg(r), "p.toml:8:1: scene.particle_radius");
  EXPECT_HAS(msg(r), "0.02");
  model::ModelConfig d = c;
  d.dt = 0.004;
  EXPECT_HAS(msg(d), "scene.dt");
  model::ModelConfig b = c;
  b.features.container_hi = Eigen::Vector3d(1, 1, 2);
  EXPECT_HAS(msg(b), "scene.container");
  // Limits before work: a machine too small for the adjoint rollout's states and workspaces
  // refuses the problem with the estimate; a bigger model needs more.
  ::setenv("SURFSUP_MEMORY_BYTES", "1000", 1);
  EXPECT_HAS(msg(c), "p.toml:8:1: the problem needs about");
  EXPECT_HAS(msg(c), "steps, ensemble 1: the adjoint rollout's states and the network's workspaces");
  ::setenv("SURFSUP_MEMORY_BYTES", "1e12", 1);
  EXPECT_EQ(msg(c), "no error");
  ::unsetenv("SURFSUP_MEMORY_BYTES");
}

TEST(Problem, OutputMetrics) {
  const std::string metric = "[output]\n[[output.metrics]]\nname = \"held\"\ntype = \"box_fraction\"\nmin = [0, 0, 0]\nmax = [1, 1, 0.5]\n";
  const Problem p = load_problem_text(base_problem() + metric, "p.toml");
  ASSERT_EQ(p.output.metrics.size(), 1u);
  EXPECT_EQ(p.output.metrics[0].first, "held");
  const std::string m = error_of(base_problem() + edit(metric, "max = [1, 1, 0.5]", "max = [1, 1, 0.5]\nsoftnes = 1"));
  EXPECT_HAS(m, "output.metrics[0]");
  EXPECT_HAS(m, "unknown key 'softnes'");
  ASSERT_EQ(p.output.metric_sense.size(), 1u);
  EXPECT_FALSE(p.output.metric_sense[0].has_value());
  const Problem q = load_problem_text(base_problem() + metric + "sense = \"minimize\"\n", "p.toml");
  ASSERT_TRUE(q.output.metric_sense[0].has_value());
  EXPECT_EQ(*q.output.metric_sense[0], Sense::kMinimize);
  const std::string bad = error_of(base_problem() + metric + "sense = \"lower\"\n");
  EXPECT_HAS(bad, "output.metrics[0].sense");
  EXPECT_HAS(bad, "unknown sense 'lower'");
}

TEST(Problem, SweepValidation) {
  std::string m = error_of(base_problem() + "[sweep]\nmethod = \"lhs\"\n");
  EXPECT_HAS(m, "sweep");
  EXPECT_HAS(m, "missing key 'starts'");
  m = error_of(base_problem() + "[sweep]\nmethod = \"list\"\ndesigns = [[0.12, 0.05], [0.5, 0.05]]\n");
  EXPECT_HAS(m, "sweep.designs");
  EXPECT_HAS(m, "outside the bounds");
  const Problem p = load_problem_text(base_problem() + "[sweep]\nmethod = \"lhs\"\nstarts = 4\n", "p.toml");
  ASSERT_TRUE(p.sweep.has_value());
  EXPECT_EQ(p.sweep->starts, 4);
}

TEST(LinearConstraint, Parses) {
  const auto c = parse_linear_constraint("2 r1 - 0.5 * r2 + r3 <= 1", {"r1", "r2", "r3"});
  EXPECT_DOUBLE_EQ(c.a[0], -2);
  EXPECT_DOUBLE_EQ(c.a[1], 0.5);
  EXPECT_DOUBLE_EQ(c.a[2], -1);
  EXPECT_DOUBLE_EQ(c.lower, -1);
  EXPECT_THROW(parse_linear_constraint("r1 r2 >= 0", {"r1", "r2"}), Error);
  EXPECT_THROW(parse_linear_constraint("r1 = 0", {"r1"}), Error);
  EXPECT_THROW(parse_linear_constraint("r1 >= x", {"r1"}), Error);
}

}  // namespace
}  // namespace surfsup::design

namespace surfsup::design {
namespace {

TEST(Problem, ParticlesFromATrajectoryFile) {
  const std::filesystem::path f = std::filesystem::temp_directory_path() / fmt::format("surfsup_design_traj_{}.h5", ::getpid());
  sph::Trajectory t;
  t.positions.dims = {2, 2, 3};
  t.positions.data = {0.5f, 0.5f, 0.7f, 0.55f, 0.5f, 0.7f, 0.5f, 0.5f, 0.69f, 0.55f, 0.5f, 0.68f};
  t.times = {0.0, 0.005};
  t.avg_density_error = t.max_density_error = {0.0, 0.0};
  t.steps = t.pressure_iterations = t.divergence_iterations = t.pushed_out = {0, 1};
  sph::write_trajectory(f, t);
  const std::string blocks = "[[scene.fluid]]\nmin = [0.4, 0.4, 0.7]\nmax = [0.6, 0.6, 0.8]\n";
  const std::string from_file = fmt::format("particles = \"{}\"\nparticles_frame = 1\n", f.string());
  const Problem p = load_problem_text(edit(base_problem(), blocks, from_file), "p.toml");
  ASSERT_TRUE(p.scene.particles.has_value());
  Positions x, v;
  initial_state(p.scene, x, v);
  ASSERT_EQ(x.rows(), 2);
  EXPECT_NEAR(x(1, 2), 0.68, 1e-6);
  EXPECT_NEAR(v(1, 2), -0.02 / 0.005, 1e-3);  // m/s from the frame before
  std::string m = error_of(edit(base_problem(), blocks, fmt::format("particles = \"{}\"\nparticles_frame = 2\n", f.string())));
  EXPECT_HAS(m, "scene.particles_frame");
  EXPECT_HAS(m, "outside the trajectory");
  m = error_of(edit(base_problem(), "[[scene.fluid]]", from_file + "[[scene.fluid]]"));
  EXPECT_HAS(m, "not both");
  m = error_of(edit(base_problem(), blocks, "particles = \"/nonexistent.h5\"\n"));
  EXPECT_HAS(m, "scene.particles");
  std::filesystem::remove(f);
}

TEST(Problem, ShippedProblemsLoad) {
  for (const char* f : {"problems/funnel.toml", "problems/bowl.toml", "problems/funnel_sweep.toml", "problems/chair.toml",
                        "problems/chair_sweep.toml"}) {
    SCOPED_TRACE(f);
    const Problem p = load_problem(f);
    EXPECT_EQ(p.checkpoint, std::filesystem::path("results/models/surfsup-v3.1.h5"));  // every shipped problem
    EXPECT_TRUE(std::filesystem::exists(p.checkpoint));  // shipped beside the problems
    EXPECT_EQ(p.scene.container.hi.z(), 2.0);
  }
  const Problem sweep = load_problem("problems/funnel_sweep.toml");
  ASSERT_TRUE(sweep.sweep.has_value());
  EXPECT_EQ(sweep.sweep->starts, 8);
}

TEST(Problem, EnsembleKeys) {
  const Problem p = load_problem_text(base_problem(), "p.toml");
  EXPECT_EQ(p.scene.ensemble, 1);
  EXPECT_DOUBLE_EQ(p.scene.ensemble_jitter, 0.2 * 0.025);
  const Problem q = load_problem_text(edit(base_problem(), "particle_radius = 0.025\n", "particle_radius = 0.025\nensemble = 4\nensemble_jitter = 0.01\n"), "p.toml");
  EXPECT_EQ(q.scene.ensemble, 4);
  EXPECT_DOUBLE_EQ(q.scene.ensemble_jitter, 0.01);
  const std::string zero = error_of(edit(base_problem(), "particle_radius = 0.025\n", "particle_radius = 0.025\nensemble = 0\n"));
  EXPECT_HAS(zero, "p.toml:");
  EXPECT_HAS(zero, "scene.ensemble");
  const std::string wide = error_of(edit(base_problem(), "particle_radius = 0.025\n", "particle_radius = 0.025\nensemble_jitter = 0.03\n"));
  EXPECT_HAS(wide, "scene.ensemble_jitter");
  const std::string type = error_of(edit(base_problem(), "particle_radius = 0.025\n", "particle_radius = 0.025\nensemble = \"two\"\n"));
  EXPECT_HAS(type, "scene.ensemble");
}

TEST(Problem, GradientSourceKeys) {
  const Problem p = load_problem_text(base_problem(), "p.toml");
  EXPECT_EQ(p.optimizer.gradient, OptimizerSpec::Gradient::kAdjoint);
  const std::string mma = "backend = \"nlopt\"\nalgorithm = \"LD_MMA\"\n";
  const Problem q = load_problem_text(base_problem(mma + "gradient = \"differences\"\ndifference_step = 0.02\n"), "p.toml");
  EXPECT_EQ(q.optimizer.gradient, OptimizerSpec::Gradient::kDifferences);
  EXPECT_DOUBLE_EQ(q.optimizer.difference_step, 0.02);
  EXPECT_DOUBLE_EQ(load_problem_text(base_problem(mma + "gradient = \"differences\"\n"), "p.toml").optimizer.difference_step, 0.01);
  const std::string unknown = error_of(base_problem(mma + "gradient = \"finite\"\n"));
  EXPECT_HAS(unknown, "p.toml:");
  EXPECT_HAS(unknown, "optimizer.gradient");
  EXPECT_HAS(unknown, "unknown gradient 'finite'");
  const std::string alone = error_of(base_problem(mma + "difference_step = 0.02\n"));
  EXPECT_HAS(alone, "optimizer.difference_step");
  EXPECT_HAS(alone, "needs gradient = \"differences\"");
  const std::string big = error_of(base_problem(mma + "gradient = \"differences\"\ndifference_step = 0.7\n"));
  EXPECT_HAS(big, "optimizer.difference_step");
  EXPECT_DOUBLE_EQ(p.optimizer.adjoint_horizon, 0.0);
  EXPECT_DOUBLE_EQ(load_problem_text(base_problem(mma + "adjoint_horizon = 12.5\n"), "p.toml").optimizer.adjoint_horizon, 12.5);
  const std::string horizon_alone = error_of(base_problem(mma + "gradient = \"differences\"\nadjoint_horizon = 10\n"));
  EXPECT_HAS(horizon_alone, "optimizer.adjoint_horizon");
  EXPECT_HAS(horizon_alone, "needs gradient = \"adjoint\"");
  EXPECT_HAS(error_of(base_problem(mma + "adjoint_horizon = -1\n")), "optimizer.adjoint_horizon");
}

}  // namespace
}  // namespace surfsup::design
