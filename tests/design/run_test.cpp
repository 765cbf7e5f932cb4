// The design layer with a tiny random model: Objective::evaluate's gradient (adjoint rollout)
// against central finite differences in double; a short design run writes every output file;
// an interrupted run resumes from its history.
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>
#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <unistd.h>

#include "core/error.h"

#include "design/objective.h"
#include "design/optimizers.h"
#include "design/rollout_evaluator.h"
#include "design/run.h"
#include "design/sweep.h"
#include "design/time_estimate.h"
#include "io/hdf5.h"
#include "io/png.h"
#include "model/adjoint_rollout.h"
#include "tests/design/problem_text.h"
#include "tests/design/tiny_model.h"

namespace surfsup::design {
namespace {
namespace fs = std::filesystem;

using test::run_problem;
using test::temp_dir;

TEST(RolloutEvaluator, GradientMatchesFiniteDifferences) {
  std::string text = run_problem("unused");
  text += R"(
[[constraints]]
type = "box_fraction"
min = [0.3, 0.3, 0.2]
max = [0.7, 0.7, 0.8]
softness = 0.05
frames = [-1]
lower = 0.1
)";
  const Problem p = load_problem_text(text, "run.toml");
  const model::Model<double> m = test::tiny_model<double>();
  RolloutEvaluator<double> ev(p, m);
  ASSERT_EQ(ev.num_constraints(), 1);
  const Eigen::Vector2d theta(0.2, 0.08);
  const EvaluatorResult r = ev.evaluate(theta, true);
  ASSERT_EQ(r.status, EvalStatus::kOk) << r.message;
  const EvaluatorResult v = ev.evaluate(theta, false);
  EXPECT_NEAR(v.value, r.value, 1e-12 * std::abs(r.value));  // forward-only gives the same J
  for (int i = 0; i < 2; ++i) {
    const double h = 1e-6;
    Eigen::Vector2d a = theta, b = theta;
    a[i] += h;
    b[i] -= h;
    const EvaluatorResult fa = ev.evaluate(a, false), fb = ev.evaluate(b, false);
    const double fd = (fa.value - fb.value) / (2 * h);
    const double fdc = (fa.constraints[0] - fb.constraints[0]) / (2 * h);
    EXPECT_NEAR(r.grad[i], fd, 1e-5 * std::max(1.0, std::abs(fd))) << "dJ/dtheta_" << i;
    EXPECT_NEAR(r.constraint_grad(0, i), fdc, 1e-5 * std::max(1e-2, std::abs(fdc))) << "dg/dtheta_" << i;
    EXPECT_GT(std::abs(r.grad[i]), 1e-8) << "the objective must depend on theta_" << i;
  }
  // An invalid shape is a failed evaluation, not an exception.
  EXPECT_EQ(ev.evaluate(Eigen::Vector2d(0.1, 0.15), true).status, EvalStatus::kInvalidShape);
}

// J and dJ/dtheta of ensemble copy `copy`, computed here without the evaluator: the design
// surface alone (the problem has no fixed surfaces), the adjoint rollout from the copy's state.
std::pair<double, Eigen::VectorXd> direct_adjoint(const Problem& p, const model::Model<double>& m,
                                                  const Eigen::VectorXd& theta, int copy) {
  const DesignSpace space(p.design);
  sdf::SdfPtr s = p.design.make_surface();
  space.apply(theta, *s);
  Positions x, v;
  initial_state(p.scene, x, v, copy);
  v *= p.scene.dt;
  const TrajectoryObjective J(p.objective.terms, p.scene.steps);
  model::TrajectoryObjective mj;
  mj.frames = J.frames();
  mj.evaluate = [&](std::span<const Positions> xs, std::span<Positions> g) {
    double value = 0;
    Positions gi;
    for (std::size_t i = 0; i < mj.frames.size(); ++i) {
      value += J.eval_frame(mj.frames[i], xs[i], &gi);
      g[i] += gi;
    }
    return value;
  };
  model::AdjointOptions o;
  o.rollout.simulator.project = true;
  o.rollout.stop_on_leave = false;
  const model::AdjointResult a = model::adjoint_rollout_from_velocity(m, s.get(), space.sdf_indices(), x, v, p.scene.steps, mj, o);
  EXPECT_TRUE(a.completed);
  return {a.J, a.dJ_dtheta};
}

TEST(RolloutEvaluator, EnsembleOfOneIsBitwiseTheSingleRollout) {
  const std::string text = test::edit(run_problem("unused"), "particle_radius = 0.025\n", "particle_radius = 0.025\nensemble = 1\n");
  const Problem p = load_problem_text(text, "run.toml");
  const model::Model<double> m = test::tiny_model<double>();
  RolloutEvaluator<double> ev(p, m);
  const Eigen::Vector2d theta(0.2, 0.08);
  const EvaluatorResult r = ev.evaluate(theta, true);
  ASSERT_EQ(r.status, EvalStatus::kOk) << r.message;
  const auto [J, g] = direct_adjoint(p, m, theta, 0);
  EXPECT_EQ(r.value, J);
  EXPECT_EQ(r.grad, g);
  EXPECT_EQ(ev.evaluate(theta, false).value, ev.evaluate(theta, false).value);
}

TEST(RolloutEvaluator, AddsThePriorToTheRolloutsObjectiveAndGradient) {
  const std::string plain = run_problem("unused");
  const std::string with = test::edit(plain, "[objective]\nsense = \"maximize\"\n",
                                      "[objective]\nsense = \"maximize\"\n[objective.prior]\nsigma = 0.05\n");
  const Problem p = load_problem_text(plain, "run.toml"), q = load_problem_text(with, "run.toml");
  const model::Model<double> m = test::tiny_model<double>();
  RolloutEvaluator<double> a(p, m), b(q, m);
  const Eigen::Vector2d theta(0.2, 0.08);
  const EvaluatorResult ra = a.evaluate(theta, true), rb = b.evaluate(theta, true);
  ASSERT_EQ(rb.status, EvalStatus::kOk) << rb.message;
  // log p = -(0.2^2 + 0.08^2) / (2 0.05^2) = -9.28, d/dtheta = -theta / 0.05^2.
  EXPECT_NEAR(rb.value - ra.value, -9.28, 1e-12);
  EXPECT_NEAR(rb.grad[0] - ra.grad[0], -80.0, 1e-9);
  EXPECT_NEAR(rb.grad[1] - ra.grad[1], -32.0, 1e-9);
  EXPECT_NEAR(b.evaluate(theta, false).value, rb.value, 1e-12);
}

TEST(RolloutEvaluator, EnsembleAveragesItsCopiesAndItsGradientMatchesFiniteDifferences) {
  const std::string text = test::edit(run_problem("unused"), "particle_radius = 0.025\n",
                                      "particle_radius = 0.025\nensemble = 3\nensemble_jitter = 0.004\n");
  const Problem p = load_problem_text(text, "run.toml");
  ASSERT_EQ(p.scene.ensemble, 3);
  // The copies: copy 0 as written, the others jittered within +-0.004 m, reproducibly.
  Positions x0, v0, x1, v1, x1b, v1b, x2, v2;
  initial_state(p.scene, x0, v0, 0);
  initial_state(p.scene, x1, v1, 1);
  initial_state(p.scene, x1b, v1b, 1);
  initial_state(p.scene, x2, v2, 2);
  EXPECT_EQ(x1, x1b);
  EXPECT_GT((x1 - x0).cwiseAbs().maxCoeff(), 0.003);
  EXPECT_LE((x1 - x0).cwiseAbs().maxCoeff(), 0.004);
  EXPECT_GT((x2 - x1).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ(v1, v0);
  EXPECT_THROW(initial_state(p.scene, x2, v2, 3), Error);

  const model::Model<double> m = test::tiny_model<double>();
  RolloutEvaluator<double> ev(p, m);
  const Eigen::Vector2d theta(0.2, 0.08);
  const EvaluatorResult r = ev.evaluate(theta, true);
  ASSERT_EQ(r.status, EvalStatus::kOk) << r.message;
  double sum = 0;
  Eigen::VectorXd gsum = Eigen::VectorXd::Zero(2);
  for (int k = 0; k < 3; ++k) {
    const auto [J, g] = direct_adjoint(p, m, theta, k);
    sum += J;
    gsum += g;
  }
  EXPECT_NEAR(r.value, sum / 3, 1e-14 * std::abs(sum));
  EXPECT_LT((r.grad - gsum / 3).norm(), 1e-12 * gsum.norm());
  EXPECT_NE(r.value, direct_adjoint(p, m, theta, 0).first);  // the copies differ
  for (int i = 0; i < 2; ++i) {
    const double h = 1e-6;
    Eigen::Vector2d a = theta, b = theta;
    a[i] += h;
    b[i] -= h;
    const double fd = (ev.evaluate(a, false).value - ev.evaluate(b, false).value) / (2 * h);
    EXPECT_NEAR(r.grad[i], fd, 1e-5 * std::max(1.0, std::abs(fd))) << "dJ/dtheta_" << i;
  }
}

TEST(RolloutEvaluator, ObjectiveGradientInOptimiserUnitsMatchesFiniteDifferences) {
  // Objective::evaluate: f = -J (maximised), x = theta / scale, df/dx = -scale dJ/dtheta.
  const Problem p = load_problem_text(run_problem("unused"), "run.toml");
  const model::Model<double> m = test::tiny_model<double>();
  RolloutEvaluator<double> ev(p, m);
  Objective obj(ev.space(), ev, {}, {});
  const Eigen::VectorXd x = ev.space().to_x(Eigen::Vector2d(0.18, 0.07));
  const Eigen::VectorXd g = obj.evaluate(x, true).grad;
  for (int i = 0; i < 2; ++i) {
    const double h = 1e-6;
    Eigen::VectorXd a = x, b = x;
    a[i] += h;
    b[i] -= h;
    const double fa = obj.evaluate(a, false).f, fb = obj.evaluate(b, false).f;
    const double fd = (fa - fb) / (2 * h);
    EXPECT_NEAR(g[i], fd, 1e-5 * std::max(1.0, std::abs(fd))) << "df/dx_" << i;
    EXPECT_GT(std::abs(g[i]), 1e-8);
  }
}

// Run options for the tests: progress only with VERBOSE set.
RunOptions quiet_run() {
  RunOptions o;
  o.verbose = std::getenv("VERBOSE") != nullptr;
  return o;
}

// The SPH verification of an ensemble: J is the mean of the copies and J_stderr the standard
// error of that mean. With two copies it is |J_0 - J_1| / 2 = |J_0 - mean| (sample sd over
// sqrt(K)), and copy 0 alone is the problem without the ensemble; one copy has none.
TEST(DesignRun, TheSphVerificationOfAnEnsembleHasItsStandardError) {
  const std::string one = run_problem("unused");
  const std::string two = test::edit(one, "particle_radius = 0.025\n", "particle_radius = 0.025\nensemble = 2\n");
  const Eigen::Vector2d theta(0.2, 0.08);
  const SphEvaluation a = sph_objective(load_problem_text(one, "run.toml"), theta);
  const SphEvaluation b = sph_objective(load_problem_text(two, "run.toml"), theta);
  ASSERT_EQ(a.status, "ok");
  ASSERT_EQ(b.status, "ok");
  EXPECT_TRUE(std::isnan(a.J_stderr));
  EXPECT_GT(std::abs(a.J - b.J), 1e-9);  // the jittered copy differs
  EXPECT_NEAR(b.J_stderr, std::abs(a.J - b.J), 1e-12);
  EXPECT_EQ(with_stderr(0.5, b.J_stderr), fmt::format("0.5 +- {:.2g}", b.J_stderr));
  EXPECT_EQ(with_stderr(0.5, a.J_stderr), "0.5");
}

TEST(DesignRun, WritesEveryOutputFile) {
  const fs::path dir = temp_dir("run");
  const Problem p = load_problem_text(
      run_problem(dir, "backend = \"nlopt\"\nalgorithm = \"LD_MMA\"\nmax_evaluations = 3\ngradient_check = true\n"
                       "[optimizer.options]\nxtol_rel = 1e-12\n"),
      "run.toml");
  ASSERT_EQ(p.output.metrics.size(), 1u);
  const model::Model<float> m = test::tiny_model<float>();
  RunOptions o = quiet_run();
  const RunSummary s = run_design(p, m, o);
  EXPECT_EQ(s.status, OptimizeStatus::kStopped) << s.message;
  EXPECT_EQ(s.evaluations, 3);
  for (const char* f : {"problem.toml", "summary.json", "gradient_check.json", "history.h5", "history.csv", "final_design.toml",
                        "final_design.stl", "initial_design.toml", "initial_design.stl", "convergence.png",
                        "designs.png", "report.md", "vtk/initial/rollout.pvd", "vtk/final/rollout.pvd", "vtk/final/surface.vtp",
                        "vtk/final/frame_0004.vtp", "png/initial_0000.png", "png/final_0004.png"})
    EXPECT_TRUE(fs::exists(dir / f)) << f;
  for (const std::string& f : s.files) EXPECT_TRUE(fs::exists(dir / f)) << f;
  // Initial, intermediate (evaluation 1: the best up to half way to the final's) and final designs.
  EXPECT_EQ(io::read_png(dir / "designs.png").width, (s.best_index >= 2 ? 3 : 2) * 400);
  std::ifstream in(dir / "summary.json");
  const nlohmann::json j = nlohmann::json::parse(in);
  EXPECT_EQ(j["evaluations"], 3);
  EXPECT_TRUE(j["sph_verification"]["J_initial"].is_number());
  EXPECT_TRUE(j["sph_verification"]["J_final"].is_number());
  EXPECT_TRUE(s.sph.done);
  // The metric under the model and under SPH, for both designs.
  EXPECT_TRUE(j["metrics_sph"]["held"]["initial"].is_number());
  EXPECT_TRUE(j["metrics_sph"]["held"]["final"].is_number());
  EXPECT_TRUE(j["metrics_model"]["held"]["final"].is_number());
  EXPECT_GT(j["metrics_sph"]["held"]["initial"].get<double>(), 0.5);  // the water starts in that box
  // The gradient check (double, small steps) agrees with the adjoint.
  std::ifstream gin(dir / "gradient_check.json");
  const nlohmann::json g = nlohmann::json::parse(gin);
  EXPECT_EQ(g["status"], "ok");
  EXPECT_LT(g["max_rel_error"].get<double>(), 1e-4);
  EXPECT_FALSE(g["flat"].get<bool>());
  ASSERT_TRUE(s.gradient_check_max_rel_error.has_value());
  EXPECT_TRUE(std::isfinite(s.sph.J_final));
  // The history on disk is the run's.
  const History h = read_history(dir / "history.h5");
  ASSERT_EQ(h.records.size(), 3u);
  EXPECT_EQ(h.problem_text, p.text);
  EXPECT_TRUE(h.records[0].theta.isApprox(p.start()));
  fs::remove_all(dir);
}

// [optimizer] adjoint_horizon damps the optimiser's adjoint on purpose: the gradient check at the
// start still checks the exact adjoint (in double, against small differences) and reports the
// damped float one beside it, with its horizon.
TEST(DesignRun, TheGradientCheckChecksTheExactAdjointUnderAHorizon) {
  const fs::path dir = temp_dir("horizon");
  const Problem p = load_problem_text(
      run_problem(dir, "backend = \"nlopt\"\nalgorithm = \"LD_MMA\"\nmax_evaluations = 1\ngradient_check = true\n"
                       "adjoint_horizon = 1\n"),
      "run.toml");
  ASSERT_DOUBLE_EQ(p.optimizer.adjoint_horizon, 1.0);
  RunOptions o = quiet_run();
  run_design(p, test::tiny_model<float>(), o);
  std::ifstream gin(dir / "gradient_check.json");
  const nlohmann::json g = nlohmann::json::parse(gin);
  EXPECT_EQ(g["status"], "ok");
  EXPECT_LT(g["max_rel_error"].get<double>(), 1e-4);
  EXPECT_DOUBLE_EQ(g["adjoint_float_horizon"].get<double>(), 1.0);
  const auto exact = g["adjoint_double"].get<std::vector<double>>(), damped = g["adjoint_float"].get<std::vector<double>>();
  ASSERT_EQ(exact.size(), damped.size());
  double gap = 0, size = 0;
  for (std::size_t i = 0; i < exact.size(); ++i) {
    gap = std::max(gap, std::abs(exact[i] - damped[i]));
    size = std::max(size, std::abs(exact[i]));
  }
  EXPECT_GT(gap, 1e-2 * size) << "the optimiser's adjoint is not damped";
  fs::remove_all(dir);
}

// Water that starts 0.5 m above the ground band (and far above the funnel) reaches neither in 4 steps:
// J does not depend on r1 or r2 (the ground weight is e^-15 and less). The gradient check says the
// start is flat (adjoint and differences below the differences' rounding) with a finite relative
// error, not the quotient of two roundings (it printed 2.8e287 for the funnel at 75 steps), and
// the report says why the optimiser did not move.
TEST(DesignRun, AFlatStartIsReportedAsSuch) {
  const fs::path dir = temp_dir("flat");
  std::string text = run_problem(dir, "backend = \"nlopt\"\nalgorithm = \"LD_MMA\"\nmax_evaluations = 2\ngradient_check = true\n"
                                      "[optimizer.options]\nxtol_rel = 1e-12\n");
  text = test::edit(text, "min = [0.42, 0.42, 0.3]\nmax = [0.58, 0.58, 0.45]\nvelocity = [0.0, 0.0, -1.0]",
                    "min = [0.42, 0.42, 0.85]\nmax = [0.58, 0.58, 0.95]");
  const Problem p = load_problem_text(text, "run.toml");
  RunOptions o = quiet_run();
  const RunSummary s = run_design(p, test::tiny_model<float>(), o);
  std::ifstream gin(dir / "gradient_check.json");
  const nlohmann::json g = nlohmann::json::parse(gin);
  EXPECT_EQ(g["status"], "ok");
  EXPECT_TRUE(g["flat"].get<bool>());
  EXPECT_GT(g["resolution"].get<double>(), 0.0);
  EXPECT_LE(g["max_rel_error"].get<double>(), 1.0);
  EXPECT_TRUE(s.gradient_check_flat);
  std::ifstream rin(dir / "report.md");
  const std::string report((std::istreambuf_iterator<char>(rin)), std::istreambuf_iterator<char>());
  EXPECT_NE(report.find("The objective is flat at the start"), std::string::npos);
  fs::remove_all(dir);
}

// [optimizer] gradient = "differences": the run's recorded gradient at the start is the central
// difference of the model's J at difference_step of each range (one-sided where a side is out
// of bounds), not the adjoint; the report says so and judges each metric that has a sense.
TEST(DesignRun, TheDifferencesGradientIsWhatTheOptimiserSees) {
  const fs::path dir = temp_dir("differences");
  std::string text = run_problem(dir, "backend = \"nlopt\"\nalgorithm = \"LD_MMA\"\nmax_evaluations = 2\n"
                                      "gradient = \"differences\"\ndifference_step = 0.05\n"
                                      "[optimizer.options]\nxtol_rel = 1e-12\n");
  text = test::edit(text, "name = \"held\"\n", "name = \"held\"\nsense = \"maximize\"\n");
  const Problem p = load_problem_text(text, "run.toml");
  const model::Model<float> m = test::tiny_model<float>();
  RunOptions o = quiet_run();
  const RunSummary s = run_design(p, m, o);
  const History h = read_history(dir / "history.h5");
  ASSERT_GE(h.records.size(), 1u);
  ASSERT_TRUE(h.records[0].gradient);
  RolloutEvaluator<float> ev(p, m);
  const Eigen::VectorXd t = p.start(), lo = ev.space().theta_lower(), hi = ev.space().theta_upper();
  const EvaluatorResult adjoint = ev.evaluate(t, true);
  for (Eigen::Index i = 0; i < t.size(); ++i) {
    const double step = 0.05 * (hi[i] - lo[i]);
    Eigen::VectorXd a = t, b = t;
    a[i] = std::min(t[i] + step, hi[i]) == t[i] + step ? t[i] + step : t[i];
    b[i] = t[i] - step >= lo[i] ? t[i] - step : t[i];
    const double fd = (ev.evaluate(a, false).value - ev.evaluate(b, false).value) / (a[i] - b[i]);
    EXPECT_DOUBLE_EQ(h.records[0].grad_theta[i], fd) << i;
    EXPECT_NE(h.records[0].grad_theta[i], adjoint.grad[i]) << i;
  }
  std::ifstream rin(dir / "report.md");
  const std::string report((std::istreambuf_iterator<char>(rin)), std::istreambuf_iterator<char>());
  EXPECT_NE(report.find("Gradient: central differences of J at 0.05"), std::string::npos);
  EXPECT_NE(report.find("| held | higher |"), std::string::npos) << report;
  EXPECT_EQ(s.evaluations, 2);
  fs::remove_all(dir);
}

// Time limits before work (design/time_estimate.h): a run whose single evaluation would outlast
// its own max_seconds is refused before any evaluation, naming the file and the estimate; the
// estimate counts the rollouts of each gradient source and ensemble.
TEST(DesignRun, ARunThatCannotFinishOneEvaluationInItsTimeLimitIsRefused) {
  const fs::path dir = temp_dir("time_limit");
  const model::Model<float> m = test::tiny_model<float>();
  const std::string mma = "backend = \"nlopt\"\nalgorithm = \"LD_MMA\"\nmax_evaluations = 2\n";
  const Problem p = load_problem_text(run_problem(dir, mma + "max_seconds = 1e-7\n"), "run.toml");
  RunOptions o;
  o.verbose = false;
  try {
    run_design(p, m, o);
    FAIL() << "not refused";
  } catch (const Error& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("run.toml"), std::string::npos) << msg;
    EXPECT_NE(msg.find("max_seconds = 1e-07"), std::string::npos) << msg;
    EXPECT_NE(msg.find("ms per model step"), std::string::npos) << msg;
  }
  EXPECT_FALSE(fs::exists(dir / "history.h5"));  // no evaluation ran
  RolloutEvaluator<float> adjoint(p, m);
  const RunEstimate a = estimate_run(p, adjoint, p.start());
  EXPECT_GT(a.step_seconds, 0.0);
  EXPECT_DOUBLE_EQ(a.rollouts, kAdjointPerForward);  // one objective, no rollout constraints
  EXPECT_DOUBLE_EQ(a.evaluation_seconds, a.rollouts * p.scene.steps * a.step_seconds);
  EXPECT_DOUBLE_EQ(a.run_seconds, 2 * a.evaluation_seconds);
  std::string text = run_problem(dir, mma + "gradient = \"differences\"\n");
  text = test::edit(text, "particle_radius = 0.025\n", "particle_radius = 0.025\nensemble = 3\n");
  const Problem q = load_problem_text(text, "run.toml");
  RolloutEvaluator<float> differences(q, m);
  EXPECT_DOUBLE_EQ(estimate_run(q, differences, q.start()).rollouts, 3.0 * (1 + 2 * 2));
  EXPECT_NO_THROW(check_run_time(q, estimate_run(q, differences, q.start())));  // no max_seconds: no limit
  fs::remove_all(dir);
}

TEST(DesignRun, ResumeContinuesFromTheHistory) {
  const model::Model<float> m = test::tiny_model<float>();
  RunOptions o;
  o.verbose = false;
  o.full_outputs = false;
  const fs::path full_dir = temp_dir("full"), cut_dir = temp_dir("cut");
  const std::string opt5 = "backend = \"nlopt\"\nalgorithm = \"LD_MMA\"\nmax_evaluations = 5\n[optimizer.options]\nxtol_rel = 1e-12\n";
  const std::string opt2 = "backend = \"nlopt\"\nalgorithm = \"LD_MMA\"\nmax_evaluations = 2\n[optimizer.options]\nxtol_rel = 1e-12\n";
  Problem full = load_problem_text(run_problem(full_dir, opt5), "run.toml");
  full.output.verify_sph = false;
  const RunSummary a = run_design(full, m, o);
  ASSERT_EQ(a.evaluations, 5);

  // Interrupted after 2 evaluations (a limit here; Ctrl-C sets the same stop), then resumed with
  // the same problem text: the stored problem must match, so the limit is raised afterwards.
  Problem cut = load_problem_text(run_problem(cut_dir, opt5), "run.toml");
  cut.output.verify_sph = false;
  std::atomic<bool> stop{false};
  RunOptions oc = o;
  oc.interrupt = &stop;
  oc.progress = [&](const EvaluationRecord& r) {
    if (r.index == 1) stop = true;
    return true;
  };
  const RunSummary b = run_design(cut, m, oc);
  ASSERT_EQ(b.evaluations, 2);
  EXPECT_EQ(b.status, OptimizeStatus::kStopped);
  RunOptions orr = o;
  orr.resume = true;
  const RunSummary c = run_design(cut, m, orr);
  EXPECT_EQ(c.replayed, 2);
  ASSERT_EQ(c.evaluations, 5);
  const History hc = read_history(cut_dir / "history.h5"), ha = read_history(full_dir / "history.h5");
  ASSERT_EQ(hc.records.size(), ha.records.size());
  for (std::size_t i = 0; i < ha.records.size(); ++i) {
    EXPECT_EQ(hc.records[i].replayed, i < 2) << i;
    EXPECT_EQ(hc.records[i].x, ha.records[i].x) << i;
    EXPECT_EQ(hc.records[i].J, ha.records[i].J) << i;
  }
  // Resuming with another problem text is an error.
  Problem other = load_problem_text(run_problem(cut_dir, opt2), "run.toml");
  EXPECT_THROW(run_design(other, m, orr), Error);
  fs::remove_all(full_dir);
  fs::remove_all(cut_dir);
}

TEST(Sweep, ListStartsRunInParallelAndAreSummarised) {
  const fs::path dir = temp_dir("sweep");
  std::string t = run_problem(dir, "backend = \"nlopt\"\nalgorithm = \"LD_MMA\"\nmax_evaluations = 2\n");
  t += "\n[sweep]\nmethod = \"list\"\ndesigns = [[0.12, 0.05], [0.2, 0.1]]\nparallel = 2\n";
  Problem p = load_problem_text(t, "sweep.toml");
  p.output.verify_sph = false;
  const model::Model<float> m = test::tiny_model<float>();
  RunOptions o;
  o.verbose = false;
  const SweepSummary s = run_sweep(p, m, o);
  ASSERT_EQ(s.starts.size(), 2u);
  for (const SweepStart& st : s.starts) {
    EXPECT_EQ(st.run.evaluations, 2);
    EXPECT_TRUE(fs::exists(dir / fmt::format("start_{}", st.index) / "history.h5"));
  }
  EXPECT_TRUE(s.starts[1].theta0.isApprox(Eigen::Vector2d(0.2, 0.1)));
  EXPECT_GE(s.best_start, 0);
  for (const char* f : {"sweep.md", "sweep.csv", "robustness.png", "parameters.png", "summary.json", "final_design.stl"})
    EXPECT_TRUE(fs::exists(dir / f)) << f;
  fs::remove_all(dir);
}

// The sweep's SPH verification of its best start reports the [[output.metrics]] too, judged where
// a metric states its sense, with the same values as the SPH runs of sph_objective.
TEST(Sweep, TheBestStartsSphVerificationReportsTheMetrics) {
  const fs::path dir = temp_dir("sweep_sph");
  std::string t = run_problem(dir, "backend = \"nlopt\"\nalgorithm = \"LD_MMA\"\nmax_evaluations = 1\n");
  t = test::edit(t, "name = \"held\"\n", "name = \"held\"\nsense = \"maximize\"\n");
  t += "\n[sweep]\nmethod = \"list\"\ndesigns = [[0.12, 0.05], [0.2, 0.1]]\nparallel = 1\n";
  const Problem p = load_problem_text(t, "sweep.toml");
  RunOptions o;
  o.verbose = false;
  const SweepSummary s = run_sweep(p, test::tiny_model<float>(), o);
  ASSERT_GE(s.best_start, 0);
  ASSERT_EQ(s.sph.metrics.size(), 1u);
  const SweepStart& b = s.starts[static_cast<std::size_t>(s.best_start)];
  const SphEvaluation a = sph_objective(p, b.theta0), c = sph_objective(p, b.run.theta_final);
  EXPECT_EQ(s.sph.metrics[0].second.first, a.metrics[0]);
  EXPECT_EQ(s.sph.metrics[0].second.second, c.metrics[0]);
  std::ifstream in(dir / "summary.json");
  const nlohmann::json j = nlohmann::json::parse(in);
  EXPECT_DOUBLE_EQ(j["sph_verification_best_start"]["metrics"]["held"]["initial"].get<double>(), a.metrics[0]);
  std::ifstream md(dir / "sweep.md");
  const std::string text((std::istreambuf_iterator<char>(md)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("| held | higher | "), std::string::npos) << text;
  fs::remove_all(dir);
}

TEST(Sweep, LatinHypercubeStartsCoverEveryStratum) {
  std::string t = run_problem("unused");
  t = test::edit(t, "linear = [\"r1 - r2 >= 0.02\"]\n", "");
  t += "\n[sweep]\nmethod = \"lhs\"\nstarts = 6\n";
  t = test::edit(t, "upper = 0.2\n", "upper = 0.05\n");  // r2 < r1 always: every draw is a funnel
  const Problem p = load_problem_text(t, "lhs.toml");
  const std::vector<Eigen::VectorXd> starts = sweep_starts(p);
  ASSERT_EQ(starts.size(), 6u);
  for (int i = 0; i < 2; ++i) {
    const ParameterSpec& ps = p.design.parameters[static_cast<std::size_t>(i)];
    std::vector<int> hits(6, 0);
    for (const auto& s : starts) ++hits[static_cast<std::size_t>(std::min(5.0, std::floor(6 * (s[i] - ps.lower) / (ps.upper - ps.lower))))];
    for (int k = 0; k < 6; ++k) EXPECT_EQ(hits[static_cast<std::size_t>(k)], 1) << "parameter " << i << " stratum " << k;
  }
}

}  // namespace
}  // namespace surfsup::design

namespace surfsup::design {
namespace {

// A history whose datasets disagree in shape (a damaged file; found by tests/fuzz/fuzz_history)
// is refused with the dataset named, before any row is read; one without constraints (no
// columns) reads, the shape every unconstrained problem writes.
TEST(DesignRun, AHistoryWithInconsistentShapesIsRefused) {
  const auto dir = std::filesystem::temp_directory_path() / fmt::format("surfsup_history_shapes_{}", ::getpid());
  std::filesystem::create_directories(dir);
  const auto write = [&](Eigen::Index theta_rows) {
    io::H5File f = io::H5File::create(dir / "history.h5", kHistorySchema, kHistoryVersion);
    f.set_attr("problem_text", std::string("p"));
    f.set_attr("backend", std::string("nlopt"));
    f.write_string("names", "a\nb");
    f.write("index", std::vector<std::int32_t>{0, 1});
    f.write("x", Eigen::MatrixXd::Zero(2, 2).eval());
    f.write("theta", Eigen::MatrixXd::Zero(theta_rows, 2).eval());
    f.write("grad_x", Eigen::MatrixXd::Zero(2, 2).eval());
    f.write("grad_theta", Eigen::MatrixXd::Zero(2, 2).eval());
    f.write("constraints", Eigen::MatrixXd::Zero(2, 0).eval());
    f.write("constraint_grad", Eigen::MatrixXd::Zero(2, 0).eval());
    f.write("J", Eigen::VectorXd::Zero(2).eval());
    f.write("f", Eigen::VectorXd::Zero(2).eval());
    for (const char* flag : {"gradient", "penalised", "replayed"}) f.write(flag, std::vector<std::int32_t>{1, 0});
    f.write("seconds", Eigen::VectorXd::Zero(2).eval());
    f.write("elapsed", Eigen::VectorXd::Zero(2).eval());
    f.write_string("status", "ok\nok");
    f.write_string("message", "\n");
    f.commit();
  };
  write(2);
  const History h = read_history(dir / "history.h5");
  ASSERT_EQ(h.records.size(), 2u);
  EXPECT_EQ(h.records[0].constraints.size(), 0);
  write(1);
  try {
    read_history(dir / "history.h5");
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("inconsistent history: 'theta' is 1 x 2, expected 2 x 2"), std::string::npos) << e.what();
  }
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace surfsup::design
