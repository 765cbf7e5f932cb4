// Landscapes (design/landscape.h) with the tiny random model: grid specs and their errors, the
// files, results independent of the number of workers (a landscape correlates with itself at 1),
// resume after an interruption bitwise equal to an uninterrupted run, SPH columns; sections
// through a run's design (their specs, directions, directional gradients and record).
#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>

#include "core/error.h"
#include "core/statistics.h"
#include "design/landscape.h"
#include "design/optimizers.h"
#include "design/rollout_evaluator.h"
#include "tests/design/problem_text.h"
#include "tests/design/tiny_model.h"

namespace surfsup::design {
namespace {
namespace fs = std::filesystem;

// `parse` (a grid or section parser) refuses `spec` with an error naming it and saying `part`.
template <class Parse>
void expect_spec_error(const std::string& spec, const std::string& part, Parse parse) {
  try {
    parse(spec);
    ADD_FAILURE() << "no error for --grid '" << spec << "'";
  } catch (const Error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("--grid '" + spec + "'"), std::string::npos) << m;
    EXPECT_NE(m.find(part), std::string::npos) << m;
  }
}

void expect_error(const std::string& spec, const Problem& p, const std::string& part) {
  expect_spec_error(spec, part, [&](const std::string& g) { return parse_grid_spec(g, p); });
}

TEST(Landscape, GridSpecsAndTheirErrors) {
  const Problem p = load_problem_text(test::run_problem("unused"), "ls.toml");
  const std::vector<GridAxis> g = parse_grid_spec("r1=0.08:0.28:11,r2=0.02:0.12:6", p);
  ASSERT_EQ(g.size(), 2u);
  EXPECT_EQ(g[0].name, "r1");
  EXPECT_EQ(g[0].parameter, 0);
  EXPECT_EQ(g[1].parameter, 1);
  EXPECT_EQ(g[0].points, 11);
  EXPECT_DOUBLE_EQ(g[0].value(0), 0.08);
  EXPECT_DOUBLE_EQ(g[0].value(10), 0.28);
  EXPECT_NEAR(g[1].value(1), 0.04, 1e-15);
  EXPECT_EQ(parse_grid_spec("r2=0.05:0.05:1", p)[0].value(0), 0.05);

  expect_error("r3=0.1:0.2:3", p, "'r3' is not a free parameter");
  expect_error("r3=0.1:0.2:3", p, "free: r1, r2");
  expect_error("r1=0.01:0.2:3", p, "outside the parameter's bounds [0.06, 0.28]");
  expect_error("r1=0.1:0.3:3", p, "outside the parameter's bounds");
  expect_error("r1=0.1:0.2:0", p, "0 points");
  expect_error("r1=0.1:0.2:x", p, "points 'x' is not an integer");
  expect_error("r1=0.1:0.2", p, "is not NAME=FIRST:LAST:POINTS");
  expect_error("r1", p, "is not NAME=FIRST:LAST:POINTS");
  expect_error("r1=a:0.2:3", p, "first value 'a' is not a number");
  expect_error("r1=0.2:0.1:3", p, "exceeds last value");
  expect_error("r1=0.1:0.2:1", p, "one point needs first = last");
  expect_error("r1=0.1:0.2:3,r1=0.1:0.2:3", p, "given twice");
  expect_error("", p, "give one or two axes");
}

LandscapeSummary landscape(const Problem& p, const fs::path& dir, int workers, bool resume = false,
                           std::function<bool(const LandscapePoint&)> progress = {}, bool sph = false) {
  static const model::Model<float> m = test::tiny_model<float>();
  LandscapeOptions o;
  o.dir = dir;
  o.workers = workers;
  o.resume = resume;
  o.fd_step = 0.01;
  o.sph = sph;
  o.verbose = std::getenv("VERBOSE") != nullptr;
  o.progress = std::move(progress);
  return run_landscape(p, m, parse_grid_spec("r1=0.12:0.2:3,r2=0.02:0.08:3", p), o);
}

TEST(Landscape, FilesWorkersAndResume) {
  const fs::path d1 = test::temp_dir("ls_one"), d2 = test::temp_dir("ls_two"), d3 = test::temp_dir("ls_resume");
  const Problem p = load_problem_text(test::run_problem("unused"), "ls.toml");
  const LandscapeSummary a = landscape(p, d1, 1);
  ASSERT_EQ(a.points.size(), 9u);
  EXPECT_TRUE(a.complete);
  // r1 - r2 >= 0.02 drops no point here; every point has J, gradient, the FD and the metric.
  for (const LandscapePoint& q : a.points) {
    ASSERT_TRUE(q.feasible);
    EXPECT_EQ(q.model_status, "ok");
    EXPECT_TRUE(std::isfinite(q.model_J));
    EXPECT_TRUE(q.model_grad.allFinite());
    EXPECT_TRUE(q.model_fd.allFinite());
    ASSERT_EQ(q.model_metrics.size(), 1u);
    EXPECT_TRUE(std::isfinite(q.model_metrics[0]));
    EXPECT_FALSE(q.sph_done);
  }
  EXPECT_EQ(a.points[5].index, (std::vector<int>{1, 2}));  // the last axis fastest
  EXPECT_DOUBLE_EQ(a.points[5].theta[0], 0.16);
  EXPECT_DOUBLE_EQ(a.points[5].theta[1], 0.08);
  for (const char* f : {"landscape.h5", "landscape.csv", "landscape.png", "metric_held.png", "landscape.md", "summary.json", "problem.toml"})
    EXPECT_TRUE(fs::exists(d1 / f)) << f;
  EXPECT_TRUE(std::isnan(a.rank_correlation));  // no SPH
  EXPECT_GT(a.gradient_sign_pairs, 0);
  EXPECT_GE(a.model_best, 0);

  // Two workers: the same numbers bitwise, so the landscape correlates with itself at 1.
  const LandscapeSummary b = landscape(p, d2, 2);
  std::vector<double> ja, jb;
  for (std::size_t i = 0; i < a.points.size(); ++i) {
    EXPECT_EQ(a.points[i].model_J, b.points[i].model_J) << i;
    EXPECT_EQ(a.points[i].model_grad, b.points[i].model_grad) << i;
    ja.push_back(a.points[i].model_J);
    jb.push_back(b.points[i].model_J);
  }
  EXPECT_DOUBLE_EQ(spearman(ja, jb), 1.0);

  // Interrupted after 4 points, then resumed: 5 more computed, the result bitwise the same.
  int seen = 0;
  const LandscapeSummary c = landscape(p, d3, 1, false, [&](const LandscapePoint&) { return ++seen < 4; });
  EXPECT_FALSE(c.complete);
  EXPECT_EQ(c.evaluated, 4);
  EXPECT_TRUE(fs::exists(d3 / "landscape.md"));
  const LandscapeSummary r = landscape(p, d3, 1, true);
  EXPECT_TRUE(r.complete);
  EXPECT_EQ(r.resumed, 4);
  EXPECT_EQ(r.evaluated, 5);
  for (std::size_t i = 0; i < a.points.size(); ++i) {
    EXPECT_EQ(r.points[i].model_J, a.points[i].model_J) << i;
    EXPECT_EQ(r.points[i].model_fd, a.points[i].model_fd) << i;
    EXPECT_EQ(r.points[i].model_metrics, a.points[i].model_metrics) << i;
  }
  // Resuming with another grid or problem text is refused.
  LandscapeOptions o;
  o.dir = d3;
  o.resume = true;
  o.verbose = false;
  const model::Model<float> m = test::tiny_model<float>();
  EXPECT_THROW(run_landscape(p, m, parse_grid_spec("r1=0.12:0.2:4", p), o), Error);
  const Problem q = load_problem_text(test::edit(test::run_problem("unused"), "seed = 3", "seed = 4"), "ls.toml");
  EXPECT_THROW(run_landscape(q, m, parse_grid_spec("r1=0.12:0.2:3,r2=0.02:0.08:3", q), o), Error);
  for (const auto& d : {d1, d2, d3}) fs::remove_all(d);
}

// The run problem with its water above the funnel (the SPH solver refuses water within its
// standoff of a solid).
std::string water_above_the_funnel() {
  return test::edit(test::run_problem("unused"), "min = [0.42, 0.42, 0.3]\nmax = [0.58, 0.58, 0.45]",
                    "min = [0.42, 0.42, 0.5]\nmax = [0.58, 0.58, 0.6]");
}

LandscapeOptions sph_options(const fs::path& dir) {
  LandscapeOptions o;
  o.dir = dir;
  o.sph = true;
  o.verbose = std::getenv("VERBOSE") != nullptr;
  return o;
}

TEST(Landscape, SphColumnsAndInfeasiblePoints) {
  // A grid crossing r1 - r2 >= 0.02.
  const Problem p = load_problem_text(water_above_the_funnel(), "ls.toml");
  const fs::path d = test::temp_dir("ls_sph");
  static const model::Model<float> m = test::tiny_model<float>();
  const LandscapeOptions o = sph_options(d);
  const LandscapeSummary s = run_landscape(p, m, parse_grid_spec("r1=0.08:0.12:3,r2=0.04:0.1:3", p), o);
  ASSERT_EQ(s.points.size(), 9u);
  int infeasible = 0;
  for (const LandscapePoint& q : s.points) {
    const bool ok = q.theta[0] - q.theta[1] >= 0.02 - 1e-12;
    EXPECT_EQ(q.feasible, ok) << q.theta.transpose();
    infeasible += !q.feasible;
    if (!q.feasible) {
      EXPECT_EQ(q.model_status, "infeasible");
      EXPECT_FALSE(q.model_done);
      continue;
    }
    EXPECT_TRUE(q.sph_done);
    EXPECT_EQ(q.sph_status, "ok");
    EXPECT_TRUE(std::isfinite(q.sph_J));
    ASSERT_EQ(q.sph_metrics.size(), 1u);
    EXPECT_GE(q.sph_metrics[0], 0.0);
  }
  EXPECT_EQ(infeasible, 3);  // (0.08, 0.07), (0.08, 0.10) and (0.10, 0.10)
  EXPECT_EQ(s.sph_ranked, 6);
  EXPECT_GE(s.sph_rank_of_model_best, 1);
  EXPECT_LE(s.sph_rank_of_model_best, 6);
  fs::remove_all(d);
}

// With an ensemble every SPH value has its standard error (CSV column, record, resume), and the
// model's best point has a resolved rank: 1 + the points better by more than twice the standard
// error of the difference, never above the plain rank.
TEST(Landscape, AnEnsemblesSphValuesHaveStandardErrorsAndAResolvedRank) {
  const Problem p = load_problem_text(
      test::edit(water_above_the_funnel(), "particle_radius = 0.025\n", "particle_radius = 0.025\nensemble = 2\n"), "ls.toml");
  const fs::path d = test::temp_dir("ls_se");
  static const model::Model<float> m = test::tiny_model<float>();
  LandscapeOptions o = sph_options(d);
  const std::vector<GridAxis> grid = parse_grid_spec("r1=0.12:0.2:3,r2=0.04:0.08:2", p);
  const LandscapeSummary s = run_landscape(p, m, grid, o);
  ASSERT_EQ(s.points.size(), 6u);
  for (const LandscapePoint& q : s.points) {
    EXPECT_TRUE(std::isfinite(q.sph_J_stderr)) << q.theta.transpose();
    EXPECT_GE(q.sph_J_stderr, 0.0);
  }
  ASSERT_GE(s.model_best, 0);
  const LandscapePoint& b = s.points[static_cast<std::size_t>(s.model_best)];
  int resolved = 1;
  for (const LandscapePoint& q : s.points)
    resolved += q.sph_J > b.sph_J && q.sph_J - b.sph_J > 2 * std::hypot(q.sph_J_stderr, b.sph_J_stderr);
  EXPECT_EQ(s.sph_resolved_rank_of_model_best, resolved);
  EXPECT_LE(s.sph_resolved_rank_of_model_best, s.sph_rank_of_model_best);
  std::ifstream csv(d / "landscape.csv");
  std::string header;
  std::getline(csv, header);
  EXPECT_NE(header.find(",sph_J,sph_J_stderr,"), std::string::npos) << header;
  // Resumed from the record, the standard errors come back bit for bit.
  o.resume = true;
  const LandscapeSummary r = run_landscape(p, m, grid, o);
  EXPECT_EQ(r.resumed, 6);
  for (std::size_t i = 0; i < r.points.size(); ++i) EXPECT_EQ(r.points[i].sph_J_stderr, s.points[i].sph_J_stderr);
  fs::remove_all(d);
}

void expect_section_error(const std::string& spec, const Problem& p, const Eigen::VectorXd& through, const std::string& part) {
  expect_spec_error(spec, part, [&](const std::string& g) { return parse_section_spec(g, p, through); });
}

TEST(Landscape, SectionSpecsDirectionsAndTheirErrors) {
  const Problem p = load_problem_text(test::run_problem("unused"), "ls.toml");
  const Eigen::VectorXd start = p.start(), through = start + Eigen::Vector2d(0.04, -0.01);
  const std::vector<GridAxis> g = parse_section_spec("t=-0.5:1.5:5,s=-1:1:3", p, through);
  ASSERT_EQ(g.size(), 2u);
  EXPECT_TRUE(g[0].section() && g[1].section());
  EXPECT_EQ(g[0].name, "t");
  EXPECT_EQ(g[1].name, "s");
  EXPECT_EQ(g[0].direction, Eigen::VectorXd(through - start));           // t = 1 is the through design
  EXPECT_NEAR(g[1].direction.dot(g[0].direction), 0.0, 1e-15);          // s runs across it
  EXPECT_NEAR(g[1].direction.norm(), g[0].direction.norm(), 1e-15);      // at the same scale
  EXPECT_EQ(parse_section_spec("t=-0.5:1.5:5,s=-1:1:3", p, through)[1].direction, g[1].direction);  // reproducible
  const Problem q = load_problem_text(test::edit(test::run_problem("unused"), "seed = 3", "seed = 4"), "ls.toml");
  const Eigen::VectorXd e4 = parse_section_spec("t=0:1:2,s=-1:1:3", q, through)[1].direction;
  EXPECT_NEAR(std::abs(e4.dot(g[1].direction)), g[1].direction.squaredNorm(), 1e-15);  // in 2-D only the sign may change
  EXPECT_EQ(parse_section_spec("t=0:1:3", p, through).size(), 1u);

  expect_section_error("s=0:1:3", p, through, "a section's axes are t");
  expect_section_error("t=0:1:3,r1=0:1:3", p, through, "a section's axes are t");
  expect_section_error("t=0:1:3,s=0:1:3,s=0:1:3", p, through, "3 axes");
  expect_section_error("t=0:1:0", p, through, "0 points");
  expect_section_error("t=1:0:3", p, through, "exceeds last value");
  expect_section_error("t=0:1:3", p, start, "equals the start");
  expect_section_error("t=0:1:3", p, Eigen::VectorXd::Zero(3), "has 3 values");
  expect_section_error("", p, through, "give t=FIRST:LAST:POINTS");
}

TEST(Landscape, ASectionsPointsGradientsAndRecord) {
  const Problem p = load_problem_text(test::run_problem("unused"), "ls.toml");
  const Eigen::VectorXd start = p.start(), through = start + Eigen::Vector2d(0.03, -0.01);
  const std::vector<GridAxis> axes = parse_section_spec("t=0:1:3,s=-0.5:0.5:3", p, through);
  static const model::Model<float> m = test::tiny_model<float>();
  const fs::path d = test::temp_dir("ls_section");
  LandscapeOptions o;
  o.dir = d;
  o.fd_step = 0.01;
  o.verbose = std::getenv("VERBOSE") != nullptr;
  const LandscapeSummary s = run_landscape(p, m, axes, o);
  ASSERT_EQ(s.points.size(), 9u);
  EXPECT_TRUE(s.complete);
  // theta = start + t (through - start) + s e: (t, s) = (0, 0) is the start, (1, 0) the through design.
  EXPECT_EQ(s.points[1].theta, start);
  EXPECT_NEAR((s.points[7].theta - through).norm(), 0.0, 1e-15);
  EXPECT_EQ(s.through_point, 7);
  EXPECT_NEAR((s.points[5].theta - (start + 0.5 * (through - start) + 0.5 * axes[1].direction)).norm(), 0.0, 1e-15);
  // The gradient columns are directional derivatives: the evaluator's full gradient along each axis.
  RolloutEvaluator<float> ev(p, m);
  for (std::size_t k : {0u, 4u, 8u}) {
    const LandscapePoint& q = s.points[k];
    ASSERT_EQ(q.model_status, "ok");
    const EvaluatorResult r = ev.evaluate(q.theta, true);
    EXPECT_DOUBLE_EQ(q.model_grad[0], r.grad.dot(axes[0].direction)) << k;
    EXPECT_DOUBLE_EQ(q.model_grad[1], r.grad.dot(axes[1].direction)) << k;
    // The difference along t at 1 % of the axis (the step 0.01 (last - first) times the direction).
    const double h = 0.01;
    const double fd = (ev.evaluate(q.theta + h * axes[0].direction, false).value -
                       ev.evaluate(q.theta - h * axes[0].direction, false).value) / (2 * h);
    EXPECT_DOUBLE_EQ(q.model_fd[0], fd) << k;
  }
  const std::string md = [&] {
    std::ifstream in(d / "landscape.md");
    return std::string(std::istreambuf_iterator<char>(in), {});
  }();
  EXPECT_NE(md.find("The through design (t = 1, s = 0)"), std::string::npos) << md;
  EXPECT_NE(md.find("theta = start + t (through - start) + s e"), std::string::npos);
  // A resume with another through design is refused, not mixed into this record.
  o.resume = true;
  EXPECT_THROW(run_landscape(p, m, parse_section_spec("t=0:1:3,s=-0.5:0.5:3", p, through + Eigen::Vector2d(0.001, 0)), o), Error);
  EXPECT_EQ(run_landscape(p, m, axes, o).resumed, 9);
  fs::remove_all(d);
}

TEST(Landscape, TheThroughDesignIsARunsFinalOne) {
  const Problem p = load_problem_text(test::run_problem("unused"), "ls.toml");
  const fs::path d = test::temp_dir("ls_through");
  fs::create_directories(d);
  const auto write = [&](const std::string& name, const std::string& text) {
    std::ofstream(d / name) << text;
    return d / name;
  };
  const Eigen::VectorXd t = read_run_design(write("ok.json", R"({"parameters": ["r1", "r2"], "final": {"theta": [0.2, 0.05]}})"), p);
  EXPECT_EQ(t, Eigen::Vector2d(0.2, 0.05));
  const auto expect = [&](const fs::path& f, const std::string& part) {
    try {
      read_run_design(f, p);
      ADD_FAILURE() << "no error for " << f;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(f.string()), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(part), std::string::npos) << e.what();
    }
  };
  expect(write("garbage.json", "\x01\x02{"), "not a JSON file");
  expect(write("other.json", R"({"status": "ok"})"), "not a design run's summary.json");
  expect(write("names.json", R"({"parameters": ["r1", "r3"], "final": {"theta": [0.2, 0.05]}})"), "are not the free parameters");
  expect(write("short.json", R"({"parameters": ["r1", "r2"], "final": {"theta": [0.2]}})"), "are not the free parameters");
  expect(write("kind.json", R"({"parameters": ["r1", "r2"], "final": {"theta": "x"}})"), "malformed");
  expect(d / "missing.json", "cannot open it");
  fs::remove_all(d);
}

}  // namespace
}  // namespace surfsup::design
