#include "design/run.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <mutex>
#include <numeric>
#include <optional>
#include <sstream>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "core/atomic_path.h"
#include "core/error.h"
#include "design/code_neighbours.h"
#include "design/difference_gradient.h"
#include "design/optimizers.h"
#include "design/rollout_evaluator.h"
#include "design/time_estimate.h"
#include "io/draw.h"
#include "io/hdf5.h"
#include "io/mesh_io.h"
#include "io/plot.h"
#include "io/png.h"
#include "io/vtk.h"
#include "sdf/csg.h"
#include "sdf/deep_sdf_shape.h"
#include "sdf/grid_sdf.h"
#include "sdf/marching_cubes.h"
#include "sdf/render.h"
#include "sdf/surface_toml.h"
#include "sph/dfsph.h"

namespace surfsup::design {
namespace fs = std::filesystem;
using json = nlohmann::json;

std::mutex& hdf5_mutex() {
  static std::mutex m;
  return m;
}

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::string one_line(std::string s) {
  for (char& c : s)
    if (c == '\n' || c == '\r') c = ' ';
  return s;
}

std::vector<double> to_std(const Eigen::VectorXd& v) { return {v.data(), v.data() + v.size()}; }

json num(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

// "r1 = 0.12, r2 = 0.05" for a progress line; past 8 parameters (a DeepSDF code) the first 3 and
// the vector's norm, which is what a reader can follow (history.csv has every entry).
std::string theta_text(const std::vector<std::string>& names, const Eigen::VectorXd& t) {
  constexpr Eigen::Index kShown = 3, kAll = 8;
  const Eigen::Index shown = t.size() > kAll ? kShown : t.size();
  std::string s;
  for (Eigen::Index i = 0; i < shown; ++i) s += fmt::format("{}{} = {:.5g}", i ? ", " : "", names[static_cast<std::size_t>(i)], t[i]);
  if (shown < t.size()) s += fmt::format(", ... ({} parameters, |theta| = {:.5g})", t.size(), t.norm());
  return s;
}

}  // namespace

// ---- history --------------------------------------------------------------------------------

void write_history(const fs::path& dir, const std::vector<EvaluationRecord>& history,
                   const std::vector<std::string>& names, const std::string& problem_text, const std::string& backend) {
  const Eigen::Index E = static_cast<Eigen::Index>(history.size());
  const Eigen::Index n = static_cast<Eigen::Index>(names.size());
  Eigen::Index m = 0;
  for (const auto& r : history) m = std::max<Eigen::Index>(m, r.constraints.size());
  Eigen::MatrixXd X(E, n), Th(E, n), G(E, n), Gt(E, n), C(E, m), CG(E, m * n);
  Eigen::VectorXd J(E), F(E), sec(E), ela(E);
  std::vector<std::int32_t> idx, grad, pen, rep;
  std::string status, message;
  for (Eigen::Index e = 0; e < E; ++e) {
    const EvaluationRecord& r = history[static_cast<std::size_t>(e)];
    X.row(e) = r.x.transpose();
    Th.row(e) = r.theta.transpose();
    G.row(e) = r.grad_x.size() == n ? Eigen::RowVectorXd(r.grad_x.transpose()) : Eigen::RowVectorXd::Constant(n, kNaN);
    Gt.row(e) = r.grad_theta.size() == n ? Eigen::RowVectorXd(r.grad_theta.transpose()) : Eigen::RowVectorXd::Constant(n, kNaN);
    C.row(e).setConstant(kNaN);
    CG.row(e).setConstant(kNaN);
    if (r.constraints.size() == m) C.row(e) = r.constraints.transpose();
    if (r.constraint_grad.rows() == m && r.constraint_grad.cols() == n)
      for (Eigen::Index j = 0; j < m; ++j) CG.block(e, j * n, 1, n) = r.constraint_grad.row(j);
    J[e] = r.J;
    F[e] = r.f;
    sec[e] = r.seconds;
    ela[e] = r.elapsed;
    idx.push_back(r.index);
    grad.push_back(r.gradient);
    pen.push_back(r.penalised);
    rep.push_back(r.replayed);
    status += std::string(e ? "\n" : "") + to_string(r.status);
    message += std::string(e ? "\n" : "") + one_line(r.message);
  }
  {
    std::lock_guard<std::mutex> lock(hdf5_mutex());
    io::H5File f = io::H5File::create(dir / "history.h5", kHistorySchema, kHistoryVersion);
    f.set_attr("problem_text", problem_text);
    f.set_attr("backend", backend);
    std::string nm;
    for (const auto& s : names) nm += (nm.empty() ? "" : "\n") + s;
    f.write_string("names", nm);
    f.write("index", idx);
    f.write("x", X);
    f.write("theta", Th);
    f.write("grad_x", G);
    f.write("grad_theta", Gt);
    f.write("constraints", C);
    f.write("constraint_grad", CG);
    f.write("J", J);
    f.write("f", F);
    f.write("gradient", grad);
    f.write("penalised", pen);
    f.write("replayed", rep);
    f.write("seconds", sec);
    f.write("elapsed", ela);
    f.write_string("status", status);
    f.write_string("message", message);
    f.commit();
  }
  std::string csv = "index,status,J,f";
  for (const auto& s : names) csv += "," + s;
  for (const auto& s : names) csv += ",dJ_d" + s;
  for (Eigen::Index j = 0; j < m; ++j) csv += fmt::format(",g{}", j);
  csv += ",gradient,penalised,replayed,seconds,elapsed,message\n";
  for (const auto& r : history) {
    csv += fmt::format("{},{},{:.17g},{:.17g}", r.index, to_string(r.status), r.J, r.f);
    for (Eigen::Index i = 0; i < n; ++i) csv += fmt::format(",{:.17g}", r.theta[i]);
    for (Eigen::Index i = 0; i < n; ++i) csv += fmt::format(",{:.17g}", r.grad_theta.size() == n ? r.grad_theta[i] : kNaN);
    for (Eigen::Index j = 0; j < m; ++j) csv += fmt::format(",{:.17g}", r.constraints.size() == m ? r.constraints[j] : kNaN);
    std::string msg = one_line(r.message);
    for (char& c : msg)
      if (c == '"') c = '\'';
    csv += fmt::format(",{},{},{},{:.6g},{:.6g},\"{}\"\n", int(r.gradient), int(r.penalised), int(r.replayed), r.seconds,
                       r.elapsed, msg);
  }
  write_file_atomic(dir / "history.csv", csv);
}

History read_history(const fs::path& h5) {
  std::lock_guard<std::mutex> lock(hdf5_mutex());
  io::H5File f = io::H5File::open(h5, kHistorySchema, kHistoryVersion);
  History h;
  h.problem_text = f.get_attr<std::string>("problem_text");
  h.backend = f.get_attr<std::string>("backend");
  const auto idx = f.read<std::vector<std::int32_t>>("index");
  const auto X = f.read<Eigen::MatrixXd>("x");
  const auto Th = f.read<Eigen::MatrixXd>("theta");
  const auto G = f.read<Eigen::MatrixXd>("grad_x");
  const auto Gt = f.read<Eigen::MatrixXd>("grad_theta");
  const auto C = f.read<Eigen::MatrixXd>("constraints");
  const auto CG = f.read<Eigen::MatrixXd>("constraint_grad");
  const auto J = f.read<Eigen::VectorXd>("J");
  const auto F = f.read<Eigen::VectorXd>("f");
  const auto grad = f.read<std::vector<std::int32_t>>("gradient");
  const auto pen = f.read<std::vector<std::int32_t>>("penalised");
  const auto rep = f.read<std::vector<std::int32_t>>("replayed");
  const auto sec = f.read<Eigen::VectorXd>("seconds");
  const auto ela = f.read<Eigen::VectorXd>("elapsed");
  std::vector<std::string> status, message;
  {
    std::istringstream s(f.read_string("status")), m(f.read_string("message"));
    for (std::string line; std::getline(s, line);) status.push_back(line);
    for (std::string line; std::getline(m, line);) message.push_back(line);
  }
  const std::size_t E = idx.size();
  if (static_cast<std::size_t>(X.rows()) != E || status.size() != E)
    fail("{}: inconsistent history ({} indices, {} rows of x, {} statuses)", h5.string(), E, X.rows(), status.size());
  message.resize(E);
  const Eigen::Index n = X.cols(), m = C.cols();
  // Every dataset's shape against the index count and x's width, before any row is read.
  const auto rows = static_cast<Eigen::Index>(E);
  const auto check_shape = [&](const char* name, Eigen::Index r, Eigen::Index c, Eigen::Index want_c) {
    if (r != rows || c != want_c) fail("{}: inconsistent history: '{}' is {} x {}, expected {} x {}", h5.string(), name, r, c, rows, want_c);
  };
  check_shape("theta", Th.rows(), Th.cols(), n);
  check_shape("grad_x", G.rows(), G.cols(), n);
  check_shape("grad_theta", Gt.rows(), Gt.cols(), n);
  check_shape("constraint_grad", CG.rows(), CG.cols(), m * n);
  check_shape("constraints", C.rows(), m, m);
  check_shape("J", J.size(), 1, 1);
  check_shape("f", F.size(), 1, 1);
  check_shape("seconds", sec.size(), 1, 1);
  check_shape("elapsed", ela.size(), 1, 1);
  for (const auto* v : {&grad, &pen, &rep})
    if (v->size() != E) fail("{}: inconsistent history: a flag dataset has {} entries for {} evaluations", h5.string(), v->size(), E);
  for (std::size_t e = 0; e < E; ++e) {
    const auto k = static_cast<Eigen::Index>(e);
    EvaluationRecord r;
    r.index = idx[e];
    r.x = X.row(k).transpose();
    r.theta = Th.row(k).transpose();
    r.J = J[k];
    r.f = F[k];
    r.gradient = grad[e] != 0;
    r.penalised = pen[e] != 0;
    r.replayed = rep[e] != 0;
    r.status = parse_eval_status(status[e]);
    r.message = message[e];
    r.seconds = sec[k];
    r.elapsed = ela[k];
    if (r.gradient) {
      r.grad_x = G.row(k).transpose();
      if (r.status == EvalStatus::kOk) {
        r.grad_theta = Gt.row(k).transpose();
        r.constraint_grad.resize(m, n);
        for (Eigen::Index j = 0; j < m; ++j) r.constraint_grad.row(j) = CG.block(k, j * n, 1, n);
      }
    }
    // (m = 0: C has no columns, and no row of it is taken: an empty matrix has no data pointer.)
    if (r.status == EvalStatus::kOk && m > 0) r.constraints = C.row(k).transpose();
    h.records.push_back(std::move(r));
  }
  return h;
}

// ---- SPH verification ---------------------------------------------------------------------

SphEvaluation sph_objective(const Problem& problem, const Eigen::VectorXd& theta) {
  sdf::SdfPtr design_surface = problem.design.make_surface();
  DesignSpace(problem.design).apply(theta, *design_surface);
  const SphSceneParts parts = sph_scene_parts(problem.scene, std::move(design_surface));
  const TrajectoryObjective J(problem.objective.terms, problem.scene.steps);
  const std::vector<TrajectoryObjective> metrics = metric_objectives(problem);
  SphEvaluation out;
  out.metrics.assign(metrics.size(), 0.0);
  out.status = "ok";
  const int copies = problem.scene.ensemble;
  const auto failed = [&](std::string why) {
    out.status = std::move(why);
    out.J = kNaN;
    out.metrics.assign(metrics.size(), kNaN);
    return out;
  };
  std::vector<double> per_copy;  // each copy's J, without the prior term
  for (int k = 0; k < copies; ++k) {
    const std::string tag = copies > 1 ? fmt::format("ensemble copy {}: ", k) : std::string();
    Positions x0, v0;
    initial_state(problem.scene, x0, v0, k);
    // A design may reach into the starting water, closer than the solver's standoff: the ground
    // truth cannot run that scene, which is this design's outcome (a status), not an error of the run.
    std::optional<sph::Solver> made;
    try {
      made.emplace(problem.scene.sph, parts.container, parts.surfaces, x0, v0);
    } catch (const Error& e) {
      return failed(fmt::format("{}not simulated: {}", tag, e.what()));
    }
    sph::Solver& solver = *made;
    std::vector<Positions> frames{solver.positions()};
    for (int t = 1; t <= problem.scene.steps; ++t) {
      const sph::FrameDiagnostics d = solver.step_frame();
      if (d.status != sph::RunStatus::kOk) return failed(fmt::format("{}{} at frame {}", tag, sph::to_string(d.status), t));
      frames.push_back(solver.positions());
    }
    per_copy.push_back(J.eval(frames, nullptr));
    for (std::size_t j = 0; j < metrics.size(); ++j) out.metrics[j] += metrics[j].eval(frames, nullptr);
    if (k == 0) out.frames = std::move(frames);
  }
  // Summed in copy order (as J always was), so one copy's J and every earlier mean are unchanged.
  const double mean = std::accumulate(per_copy.begin(), per_copy.end(), 0.0) / copies;
  if (copies > 1) {
    const double ss = std::accumulate(per_copy.begin(), per_copy.end(), 0.0,
                                      [mean](double acc, double v) { return acc + (v - mean) * (v - mean); });
    out.J_stderr = std::sqrt(ss / (copies - 1) / copies);
  }
  out.J = mean + problem.objective.prior_term(theta, nullptr);
  for (double& v : out.metrics) v /= copies;
  return out;
}

// ---- outputs ------------------------------------------------------------------------------

io::TriangleMesh design_mesh(const sdf::Sdf& s, const Problem& p, int resolution) {
  sdf::Aabb b = s.bounds();
  if (!b.bounded()) b = p.scene.container;
  const double margin = 3.0 * (b.hi - b.lo).maxCoeff() / resolution;
  return sdf::mesh_sdf(s, b.lo.array() - margin, b.hi.array() + margin, resolution);
}

namespace {

io::TriangleMesh mesh_of(const sdf::Sdf& s, const Problem& p) { return design_mesh(s, p, p.output.mesh_resolution); }

std::vector<int> picture_frames(int steps, int count) {
  std::vector<int> out;
  for (int k = 0; k < count; ++k) {
    const int f = count == 1 ? steps : static_cast<int>(std::lround(static_cast<double>(k) * steps / (count - 1)));
    if (out.empty() || out.back() != f) out.push_back(f);
  }
  return out;
}

// The region worth picturing: the surfaces and the fluid blocks down to the floor, padded.
sdf::Aabb picture_box(const Problem& p, const sdf::Sdf& solid) {
  sdf::Aabb b = solid.bounds();
  if (!b.bounded()) return p.scene.container;
  for (const auto& f : p.scene.fluid) {
    b.lo = b.lo.cwiseMin(f.lo);
    b.hi = b.hi.cwiseMax(f.hi);
  }
  if (p.scene.particles && p.scene.particles->rows() > 0) {
    b.lo = b.lo.cwiseMin(p.scene.particles->colwise().minCoeff().transpose());
    b.hi = b.hi.cwiseMax(p.scene.particles->colwise().maxCoeff().transpose());
  }
  b.lo.array() -= 0.1;
  b.hi.array() += 0.1;
  b.lo = b.lo.cwiseMax(p.scene.container.lo);
  b.hi = b.hi.cwiseMin(p.scene.container.hi);
  b.lo.z() = p.scene.container.lo.z();
  return b;
}

void write_rollout_files(const fs::path& dir, const std::string& tag, const std::vector<Positions>& frames,
                         const sdf::SdfPtr& solid, const io::TriangleMesh& mesh, const Problem& p,
                         std::vector<std::string>& files) {
  if (p.output.vtk) {
    const fs::path vd = dir / "vtk" / tag;
    fs::create_directories(vd);
    std::vector<std::pair<double, std::string>> series;
    for (std::size_t t = 0; t < frames.size(); ++t) {
      const std::string name = fmt::format("frame_{:04d}.vtp", t);
      io::write_vtp_points(vd / name, frames[t]);
      series.emplace_back(static_cast<double>(t) * p.scene.dt, name);
    }
    io::write_pvd(vd / "rollout.pvd", series);
    io::write_vtp_mesh(vd / "surface.vtp", mesh);
    files.push_back(fmt::format("vtk/{}/rollout.pvd", tag));
    files.push_back(fmt::format("vtk/{}/surface.vtp", tag));
  }
  if (p.output.png) {
    fs::create_directories(dir / "png");
    const sdf::Aabb box = picture_box(p, *solid);
    const sdf::SdfPtr pictured = sdf::sampled_if_costly(solid, box, p.output.mesh_resolution);
    for (int f : picture_frames(static_cast<int>(frames.size()) - 1, p.output.png_frames)) {
      sdf::RenderOptions ro;
      ro.width = 480;
      ro.height = 360;
      ro.frame = box;
      ro.shadows = false;
      ro.particles = &frames[static_cast<std::size_t>(f)];
      ro.particle_radius = p.scene.particle_radius;
      const std::string name = fmt::format("png/{}_{:04d}.png", tag, f);
      io::write_png(dir / name, sdf::render(*pictured, ro));
      files.push_back(name);
    }
  }
}

sdf::SdfPtr solid_of(const Problem& p, sdf::SdfPtr design) {
  SphSceneParts parts = sph_scene_parts(p.scene, design);
  if (parts.surfaces.size() == 1) return parts.surfaces[0];
  return std::make_shared<sdf::Csg>(sdf::CsgOp::kUnion, parts.surfaces);
}

void write_convergence(const fs::path& path, const std::vector<EvaluationRecord>& h, Sense sense) {
  io::PlotSeries all{"J per evaluation", {}, {}, {31, 119, 180}, false, true};
  io::PlotSeries best{"best so far", {}, {}, {214, 39, 40}, true, false};
  double b = sense == Sense::kMaximize ? -INFINITY : INFINITY;
  for (const auto& r : h) {
    if (r.status != EvalStatus::kOk) continue;
    all.x.push_back(r.index);
    all.y.push_back(r.J);
    b = sense == Sense::kMaximize ? std::max(b, r.J) : std::min(b, r.J);
    best.x.push_back(r.index);
    best.y.push_back(b);
  }
  if (all.x.empty()) return;
  io::PlotOptions o;
  o.title = "convergence";
  o.x_label = "evaluation";
  o.y_label = "objective J (learned model)";
  io::write_png(path, io::line_plot({all, best}, o));
}

}  // namespace

// ---- the run -------------------------------------------------------------------------------

// designs.png (the paper's Fig. 10): the initial design, an intermediate one (the best evaluation
// up to half way to the final's) and the final design, each with the learned rollout's water at
// the last frame, side by side and captioned. False if there is nothing to draw.
bool write_design_sequence(const fs::path& path, const Problem& p, RolloutEvaluator<float>& evaluator,
                           const std::vector<EvaluationRecord>& history, const Eigen::VectorXd& initial,
                           const Eigen::VectorXd& final_theta, int final_index) {
  const bool maximize = p.objective.sense == Sense::kMaximize;
  const EvaluationRecord* middle = nullptr;
  for (const EvaluationRecord& r : history)
    if (r.status == EvalStatus::kOk && r.index > 0 && r.index <= final_index / 2 &&
        (!middle || (maximize ? r.J > middle->J : r.J < middle->J)))
      middle = &r;
  std::vector<std::pair<std::string, Eigen::VectorXd>> designs = {{"initial", initial}};
  if (middle) designs.emplace_back(fmt::format("evaluation {}", middle->index), middle->theta);
  designs.emplace_back(fmt::format("final (evaluation {})", final_index), final_theta);
  const int w = 400, h = 300;
  io::Image out(w * static_cast<int>(designs.size()), h, {255, 255, 255});
  for (std::size_t k = 0; k < designs.size(); ++k) {
    const model::RolloutResult ro = evaluator.rollout_at(designs[k].second);
    if (ro.frames.empty()) return false;
    const sdf::SdfPtr solid = solid_of(p, evaluator.surface_at(designs[k].second));
    sdf::RenderOptions ro_opts;
    ro_opts.width = w;
    ro_opts.height = h;
    ro_opts.frame = picture_box(p, *solid);
    ro_opts.shadows = false;
    ro_opts.particles = &ro.frames.back();
    ro_opts.particle_radius = p.scene.particle_radius;
    const io::Image img = sdf::render(*sdf::sampled_if_costly(solid, ro_opts.frame, p.output.mesh_resolution), ro_opts);
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) out.set(static_cast<int>(k) * w + x, y, img.at(x, y));
    io::draw::text(out, static_cast<int>(k) * w + 8, 8, designs[k].first, {20, 20, 20}, 2);
  }
  io::write_png(path, out);
  return true;
}

std::string with_stderr(double value, double se) {
  return std::isfinite(se) ? fmt::format("{:.6g} +- {:.2g}", value, se) : fmt::format("{:.6g}", value);
}

namespace {
// " The difference is N times its standard error ..." where both SPH values have one, else "".
std::string difference_in_stderrs(const SphCheck& c) {
  const double se = std::hypot(c.J_initial_stderr, c.J_final_stderr);
  if (!std::isfinite(se) || !std::isfinite(c.J_final - c.J_initial)) return {};
  if (se == 0.0) return " The copies agree exactly: the difference has no spread.";
  return fmt::format(" The difference is {:.3g} times its standard error (+- {:.2g}, from the ensemble's copies).",
                     (c.J_final - c.J_initial) / se, se);
}
}  // namespace

std::string metric_verdict(const std::optional<Sense>& sense, double initial, double final) {
  if (!sense || !std::isfinite(initial) || !std::isfinite(final)) return "-";
  return (*sense == Sense::kMaximize ? final > initial : final < initial) ? "**yes**" : "no";
}

const char* better_direction(const std::optional<Sense>& sense) {
  return sense ? (*sense == Sense::kMaximize ? "higher" : "lower") : "-";
}

RunSummary run_design(const Problem& problem, const model::Model<float>& model, const RunOptions& options) {
  const auto t0 = std::chrono::steady_clock::now();
  RunSummary s;
  s.problem = problem.name;
  s.dir = options.dir ? *options.dir : problem.output.dir;
  fs::create_directories(s.dir);

  RolloutEvaluator<float> evaluator(problem, model);
  const DesignSpace& space = evaluator.space();
  const std::vector<std::string> names = space.names();
  std::unique_ptr<Optimizer> optimizer =
      make_optimizer(problem.optimizer, static_cast<int>(problem.design.linear.size()), rollout_rows(problem));
  s.backend = optimizer->name();
  ObjectiveOptions oo;
  oo.sense = problem.objective.sense;
  oo.on_failure = problem.optimizer.on_failure;
  oo.max_evaluations = problem.optimizer.max_evaluations;
  oo.max_seconds = problem.optimizer.max_seconds;
  oo.interrupt = options.interrupt;
  // The optimiser's gradient: the adjoint (the evaluator's own) or design-scale differences.
  const std::unique_ptr<DifferenceGradient> differences = differences_for(problem.optimizer, evaluator, space);
  Evaluator& gradient_source = differences ? static_cast<Evaluator&>(*differences) : evaluator;
  Objective objective(space, gradient_source, evaluator.constraint_bounds(), oo);

  s.theta_initial = options.start ? *options.start : problem.start();
  if (space.violation(s.theta_initial) > 1e-12) fail("{}: the start design violates its bounds or linear constraints", problem.file);
  // Time limits before work (design/time_estimate.h): one measured model step at the start.
  const RunEstimate estimate = estimate_run(problem, evaluator, s.theta_initial);
  check_run_time(problem, estimate);
  if (options.verbose) fmt::print(stderr, "{}: {}\n", options.log_prefix, estimate.describe());

  if (options.resume) {
    const fs::path h5 = s.dir / "history.h5";
    if (!fs::exists(h5)) fail("--resume: {} does not exist (nothing to resume)", h5.string());
    History h = read_history(h5);
    if (h.problem_text != problem.text)
      fail("--resume: {} was written for a different problem text than {} (start afresh without --resume)",
           h5.string(), problem.file);
    if (h.backend != s.backend)
      fail("--resume: {} was written by backend {}, this run uses {} (start afresh without --resume)", h5.string(),
           h.backend, s.backend);
    s.replayed = static_cast<int>(h.records.size());
    objective.replay(std::move(h.records));
    if (options.verbose) fmt::print(stderr, "{}: resuming from {} recorded evaluations\n", options.log_prefix, s.replayed);
  }
  write_file_atomic(s.dir / "problem.toml", problem.text);
  s.files.push_back("problem.toml");

  // Gradient check at the start, in double: the model cast to double, the adjoint against central
  // differences with h_i = 1e-6 (upper_i - lower_i). A rollout of a few hundred particles over
  // tens of steps is rough on scales of 1e-4 (neighbour-list changes, CSG seams), so only small
  // steps in double measure the derivative the adjoint computes; the float adjoint the optimiser
  // uses is reported beside it.
  // With [optimizer] adjoint_horizon the optimiser's adjoint is damped on purpose; the check is of
  // the exact adjoint (the code), and the float column is the damped one the optimiser uses.
  if (problem.optimizer.gradient_check && !(options.resume && fs::exists(s.dir / "gradient_check.json"))) {
    const model::Model<double> model_d = model.template cast<double>();
    Problem exact = problem;
    exact.optimizer.adjoint_horizon = 0.0;
    RolloutEvaluator<double> check(exact, model_d);
    const EvaluatorResult r0 = check.evaluate(s.theta_initial, true);
    const EvaluatorResult rf = evaluator.evaluate(s.theta_initial, true);
    json gc;
    gc["theta"] = to_std(s.theta_initial);
    gc["names"] = names;
    if (r0.status != EvalStatus::kOk) {
      gc["status"] = to_string(r0.status);
    } else {
      Eigen::VectorXd fd(space.dim());
      const Eigen::VectorXd lo = space.theta_lower(), hi = space.theta_upper();
      bool ok = true;
      // The central differences' own rounding, 4 eps (|J(a)| + |J(b)|) / (2 h) at most: the scale
      // below which a gradient cannot be checked (an objective that is flat at the start, e.g. no
      // water reached the target yet, has adjoint and differences both below it).
      double resolution = 0;
      for (int i = 0; i < space.dim(); ++i) {
        const double h = 1e-6 * std::max(hi[i] - lo[i], 1e-12);
        Eigen::VectorXd a = s.theta_initial, b = s.theta_initial;
        a[i] += h;
        b[i] -= h;
        const EvaluatorResult fa = check.evaluate(a, false), fb = check.evaluate(b, false);
        ok = ok && fa.status == EvalStatus::kOk && fb.status == EvalStatus::kOk;
        fd[i] = (fa.value - fb.value) / (2 * h);
        resolution = std::max(resolution, 4 * std::numeric_limits<double>::epsilon() *
                                              (std::abs(fa.value) + std::abs(fb.value)) / (2 * h));
      }
      const double scale = std::max({fd.cwiseAbs().maxCoeff(), resolution, 1e-300});
      const bool flat = ok && fd.cwiseAbs().maxCoeff() <= resolution && r0.grad.cwiseAbs().maxCoeff() <= resolution;
      const double err = ok ? (r0.grad - fd).cwiseAbs().maxCoeff() / scale : kNaN;
      gc["status"] = ok ? "ok" : "a finite-difference evaluation failed";
      gc["J_double"] = num(r0.value);
      gc["adjoint_double"] = to_std(r0.grad);
      gc["finite_differences_double"] = to_std(fd);
      gc["max_rel_error"] = num(err);
      gc["resolution"] = num(resolution);
      gc["flat"] = flat;
      gc["step"] = "central differences, h_i = 1e-6 (upper_i - lower_i), model cast to double";
      if (rf.status == EvalStatus::kOk) {
        gc["J_float"] = num(rf.value);
        gc["adjoint_float"] = to_std(rf.grad);
        gc["adjoint_float_horizon"] = problem.optimizer.adjoint_horizon;  // 0: exact; else damped
      }
      s.gradient_check_max_rel_error = err;
      s.gradient_check_flat = flat;
      if (options.verbose) {
        fmt::print(stderr, "{}: gradient check at the start (double; J = {:.6g}):\n", options.log_prefix, r0.value);
        const std::string float_label =
            problem.optimizer.adjoint_horizon > 0
                ? fmt::format("float adjoint damped at horizon {:g}", problem.optimizer.adjoint_horizon)
                : std::string("float adjoint");
        for (int i = 0; i < space.dim(); ++i)
          fmt::print(stderr, "  dJ/d{:<12} adjoint {:+.6e}   central differences {:+.6e}   ({} {:+.6e})\n",
                     names[static_cast<std::size_t>(i)], r0.grad[i], fd[i], float_label,
                     rf.status == EvalStatus::kOk ? rf.grad[i] : kNaN);
        fmt::print(stderr, "  max relative error {:.3g} (relative to the larger of the differences and their rounding, {:.2g})\n",
                   err, resolution);
      }
      if (flat)
        fmt::print(stderr,
                   "{}: warning: the objective is flat at the start (adjoint and central differences below {:.2g}): J "
                   "does not depend on the parameters there, so the optimiser has no direction to follow; see the "
                   "problem's frames and terms (has the water reached what the objective measures?)\n",
                   options.log_prefix, resolution);
    }
    write_file_atomic(s.dir / "gradient_check.json", gc.dump(2) + "\n");
  }
  if (fs::exists(s.dir / "gradient_check.json")) s.files.push_back("gradient_check.json");

  objective.set_callback([&](const EvaluationRecord& r) {
    if (options.verbose) {
      // Progress against the evaluation limit: elapsed time and, from the mean so far, an ETA.
      std::string eta;
      const int limit = problem.optimizer.max_evaluations;
      if (limit > 0) {
        double busy = 0;  // the evaluations' own time (the elapsed time includes the gradient check)
        for (const auto& h : objective.history()) busy += h.seconds;
        const double per = busy / static_cast<double>(objective.history().size());
        eta = fmt::format(" {}/{}, {:.0f} s, ETA {:.0f} s", r.index + 1, limit, r.elapsed, per * (limit - r.index - 1));
      }
      fmt::print(stderr, "{}: eval {:>3}{} J = {:<12.6g} {}  [{}{}, {:.2f} s;{}]\n", options.log_prefix, r.index,
                 r.replayed ? " (replayed)" : "", r.J, theta_text(names, r.theta), to_string(r.status),
                 r.gradient ? ", with gradient" : "", r.seconds, eta);
    }
    write_history(s.dir, objective.history(), names, problem.text, s.backend);
    return options.progress ? options.progress(r) : true;
  });

  const OptimizeResult res = optimizer->minimize(objective, space.to_x(s.theta_initial));  // x0 exactly as below
  s.status = res.status;
  s.message = res.message;
  s.evaluations = objective.evaluations();
  for (const auto& r : objective.history()) s.failed_evaluations += r.status != EvalStatus::kOk;
  if (s.evaluations > 0) write_history(s.dir, objective.history(), names, problem.text, s.backend);
  s.files.push_back("history.h5");
  s.files.push_back("history.csv");

  // Initial and final designs: J of the start (its recorded evaluation if the start was
  // evaluated first, as every backend does) and the best recorded evaluation.
  s.J_initial = kNaN;
  const Eigen::VectorXd x_initial = space.to_x(s.theta_initial);
  for (const auto& r : objective.history())
    if (r.x == x_initial && r.status == EvalStatus::kOk) {
      s.J_initial = r.J;
      break;
    }
  if (std::isnan(s.J_initial)) {
    // The backend never evaluated the start exactly (Ceres nudges it inside the box): do it here.
    const EvaluatorResult r0 = evaluator.evaluate(s.theta_initial, false);
    if (r0.status == EvalStatus::kOk) s.J_initial = r0.value;
  }
  const auto best = objective.best(1e-4);
  s.theta_final = best ? best->theta : s.theta_initial;
  s.J_final = best ? best->J : s.J_initial;
  s.best_index = best ? best->index : -1;
  if (options.verbose)
    fmt::print(stderr, "{}: {} ({}): {} evaluations; final {} J = {:.6g} (start J = {:.6g})\n", options.log_prefix,
               to_string(s.status), s.message, s.evaluations, theta_text(names, s.theta_final), s.J_final, s.J_initial);

  const sdf::SdfPtr initial_surface = evaluator.surface_at(s.theta_initial);
  const sdf::SdfPtr final_surface = evaluator.surface_at(s.theta_final);
  write_file_atomic(s.dir / "final_design.toml", sdf::surface_to_toml(*final_surface));
  const io::TriangleMesh final_mesh = mesh_of(*final_surface, problem);
  io::write_mesh(s.dir / "final_design.stl", final_mesh);
  s.files.push_back("final_design.toml");
  s.files.push_back("final_design.stl");

  if (options.full_outputs) {
    write_file_atomic(s.dir / "initial_design.toml", sdf::surface_to_toml(*initial_surface));
    const io::TriangleMesh initial_mesh = mesh_of(*initial_surface, problem);
    io::write_mesh(s.dir / "initial_design.stl", initial_mesh);
    s.files.push_back("initial_design.toml");
    s.files.push_back("initial_design.stl");
    if (!objective.history().empty()) {
      write_convergence(s.dir / "convergence.png", objective.history(), problem.objective.sense);
      if (fs::exists(s.dir / "convergence.png")) s.files.push_back("convergence.png");
    }
    if (problem.output.png && write_design_sequence(s.dir / "designs.png", problem, evaluator, objective.history(),
                                                    s.theta_initial, s.theta_final, s.best_index))
      s.files.push_back("designs.png");
    if (problem.output.vtk || problem.output.png) {
      for (const auto& [tag, theta, surf, mesh] :
           {std::tuple{std::string("initial"), s.theta_initial, initial_surface, initial_mesh},
            std::tuple{std::string("final"), s.theta_final, final_surface, final_mesh}}) {
        const model::RolloutResult ro = evaluator.rollout_at(theta);
        write_rollout_files(s.dir, tag, ro.frames, solid_of(problem, surf), mesh, problem, s.files);
        if (ro.frames.size() == static_cast<std::size_t>(problem.scene.steps) + 1) {
          const std::vector<double> v = evaluator.metrics_at(theta);
          for (std::size_t k = 0; k < v.size(); ++k) {
            if (s.model_metrics.size() <= k) s.model_metrics.push_back({problem.output.metrics[k].first, {kNaN, kNaN}});
            (tag == "initial" ? s.model_metrics[k].second.first : s.model_metrics[k].second.second) = v[k];
          }
        }
      }
    }
    if (problem.output.verify_sph) {
      const auto ts = std::chrono::steady_clock::now();
      if (options.verbose) fmt::print(stderr, "{}: verifying the initial and final designs with SPH ...\n", options.log_prefix);
      const SphEvaluation a = sph_objective(problem, s.theta_initial);
      const SphEvaluation b = sph_objective(problem, s.theta_final);
      s.sph = {true, a.J, b.J, a.J_stderr, b.J_stderr, {}, a.status, b.status,
               std::chrono::duration<double>(std::chrono::steady_clock::now() - ts).count()};
      for (std::size_t k = 0; k < problem.output.metrics.size(); ++k)
        s.sph.metrics.push_back({problem.output.metrics[k].first, {a.metrics[k], b.metrics[k]}});
      if (options.verbose)
        fmt::print(stderr, "{}: SPH objective: initial {} ({}), final {} ({})  [{:.1f} s]\n", options.log_prefix,
                   with_stderr(a.J, a.J_stderr), a.status, with_stderr(b.J, b.J_stderr), b.status, s.sph.seconds);
    }
  }
  s.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  // A DeepSDF design: its codes' nearest training shapes beside the family's own spread.
  std::string family_md;
  json family_json;
  {
    const std::vector<sdf::DeepSdfShape*> nodes = sdf::deep_sdf_nodes(*initial_surface);
    if (nodes.size() == 1) {
      const auto code_at = [&](const Eigen::VectorXd& theta) {
        return sdf::deep_sdf_nodes(*evaluator.surface_at(theta)).front()->code();
      };
      const sdf::DeepSdfFamily& fam = nodes.front()->family();
      const FamilySpread spread = family_spread(fam);
      family_json["shapes"] = spread.shapes;
      family_json["training_nearest_median"] = spread.nearest_median;
      family_json["training_nearest_max"] = spread.nearest_max;
      family_json["training_rms_radius"] = spread.rms_radius;
      family_json["code_sigma"] = spread.code_sigma;
      family_md = fmt::format(
          "\n## Still a member of the family\n\nThe codes' nearest training shapes (Euclidean distance in code space). "
          "For scale, the family's {} training codes: each lies {:.3g} from its nearest other one (median; at most {:.3g}), "
          "{:.3g} from their mean (rms), {:.3g} per entry (sigma).\n\n| design | nearest training shapes | norm |\n|---|---|---|\n",
          spread.shapes, spread.nearest_median, spread.nearest_max, spread.rms_radius, spread.code_sigma);
      for (const auto& [tag, theta] : {std::pair<std::string, Eigen::VectorXd>{"initial", s.theta_initial}, {"final", s.theta_final}}) {
        const CodeNeighbours nb = code_neighbours(fam, code_at(theta), 3);
        std::string cells;
        json near = json::array();
        for (const auto& [name, d] : nb.nearest) {
          cells += fmt::format("{}{} ({:.3g})", cells.empty() ? "" : ", ", name, d);
          near.push_back({{"shape", name}, {"distance", d}});
        }
        family_md += fmt::format("| {} | {} | {:.3g} |\n", tag, cells, nb.norm);
        family_json[tag] = {{"nearest", near}, {"norm", nb.norm}};
      }
    }
  }

  json j;
  j["problem"] = problem.name;
  j["problem_file"] = problem.file;
  j["backend"] = s.backend;
  j["status"] = to_string(s.status);
  j["message"] = s.message;
  j["sense"] = to_string(problem.objective.sense);
  j["evaluations"] = s.evaluations;
  j["replayed_evaluations"] = s.replayed;
  j["failed_evaluations"] = s.failed_evaluations;
  j["on_failure"] = to_string(problem.optimizer.on_failure);
  j["parameters"] = names;
  j["initial"] = {{"theta", to_std(s.theta_initial)}, {"J_model", num(s.J_initial)}};
  j["final"] = {{"theta", to_std(s.theta_final)}, {"J_model", num(s.J_final)}, {"evaluation", s.best_index}};
  if (s.sph.done)
    j["sph_verification"] = {{"J_initial", num(s.sph.J_initial)}, {"J_final", num(s.sph.J_final)},
                             {"J_initial_stderr", num(s.sph.J_initial_stderr)}, {"J_final_stderr", num(s.sph.J_final_stderr)},
                             {"status_initial", s.sph.status_initial}, {"status_final", s.sph.status_final},
                             {"final_beats_initial", (s.sph.J_final > s.sph.J_initial) ==
                                                         (problem.objective.sense == Sense::kMaximize)},
                             {"seconds", s.sph.seconds}};
  if (s.gradient_check_max_rel_error) j["gradient_check_max_rel_error"] = num(*s.gradient_check_max_rel_error);
  for (const auto& [name, v] : s.model_metrics) j["metrics_model"][name] = {{"initial", num(v.first)}, {"final", num(v.second)}};
  for (const auto& [name, v] : s.sph.metrics) j["metrics_sph"][name] = {{"initial", num(v.first)}, {"final", num(v.second)}};
  j["seconds"] = s.seconds;
  if (!family_json.is_null()) j["deep_sdf_family"] = family_json;
  s.files.push_back("summary.json");
  if (options.full_outputs) s.files.push_back("report.md");
  j["files"] = s.files;
  write_file_atomic(s.dir / "summary.json", j.dump(2) + "\n");

  if (options.full_outputs) {
    std::string md = fmt::format("# Design run: {}\n\nProblem `{}`, backend {}, objective {} ({}).\n\n", problem.name,
                                 problem.file, s.backend, to_string(problem.objective.sense),
                                 problem.objective.terms.size() == 1 ? problem.objective.terms[0].type : "weighted sum");
    md += fmt::format("Status: **{}** ({}); {} evaluations ({} replayed from a previous run, {} failed; policy {}); "
                      "{:.1f} s in all.\n\n",
                      to_string(s.status), s.message, s.evaluations, s.replayed, s.failed_evaluations,
                      to_string(problem.optimizer.on_failure), s.seconds);
    if (problem.optimizer.gradient == OptimizerSpec::Gradient::kDifferences)
      md += fmt::format("Gradient: central differences of J at {:g} of each parameter's range (`gradient = "
                        "\"differences\"`, design/difference_gradient.h), not the adjoint.\n\n",
                        problem.optimizer.difference_step);
    md += "| | ";
    for (const auto& nm : names) md += nm + " | ";
    md += "J (learned model) | J (SPH ground truth) |\n|---|";
    for (std::size_t i = 0; i < names.size(); ++i) md += "---|";
    md += "---|---|\n";
    const auto row = [&](const char* label, const Eigen::VectorXd& t, double jm, double js, double se) {
      md += fmt::format("| {} | ", label);
      for (Eigen::Index i = 0; i < t.size(); ++i) md += fmt::format("{:.5g} | ", t[i]);
      md += fmt::format("{:.6g} | {} |\n", jm, s.sph.done ? with_stderr(js, se) : std::string("not run"));
    };
    row("initial", s.theta_initial, s.J_initial, s.sph.J_initial, s.sph.J_initial_stderr);
    row("final", s.theta_final, s.J_final, s.sph.J_final, s.sph.J_final_stderr);
    if (s.sph.done) {
      const bool better = (s.sph.J_final > s.sph.J_initial) == (problem.objective.sense == Sense::kMaximize);
      md += fmt::format("\nUnder the SPH ground truth the final design is **{}** than the initial one "
                        "({:.6g} vs {:.6g}; SPH runs: {} / {}).{}\n",
                        better ? "better" : "not better", s.sph.J_final, s.sph.J_initial, s.sph.status_initial,
                        s.sph.status_final, difference_in_stderrs(s.sph));
    }
    if (!s.model_metrics.empty() || !s.sph.metrics.empty()) {
      md += "\n| metric | better | initial (model) | final (model) | initial (SPH) | final (SPH) | final better under SPH |\n"
            "|---|---|---|---|---|---|---|\n";
      for (std::size_t k = 0; k < problem.output.metrics.size(); ++k) {
        const auto cell = [](const auto& list, std::size_t i, bool fin) {
          return i < list.size() ? fmt::format("{:.4g}", fin ? list[i].second.second : list[i].second.first) : std::string("-");
        };
        const std::optional<Sense> sense = problem.output.metric_sense[k];
        const std::string verdict = k < s.sph.metrics.size()
                                        ? metric_verdict(sense, s.sph.metrics[k].second.first, s.sph.metrics[k].second.second)
                                        : "-";
        md += fmt::format("| {} | {} | {} | {} | {} | {} | {} |\n", problem.output.metrics[k].first,
                          better_direction(sense), cell(s.model_metrics, k, false),
                          cell(s.model_metrics, k, true), cell(s.sph.metrics, k, false), cell(s.sph.metrics, k, true), verdict);
      }
    }
    if (s.gradient_check_max_rel_error)
      md += fmt::format("\nGradient check at the start: adjoint vs central differences, max relative error {:.3g} "
                        "(`gradient_check.json`).\n",
                        *s.gradient_check_max_rel_error);
    if (s.gradient_check_flat)
      md += "\n**The objective is flat at the start**: adjoint and central differences are both below the differences' "
            "rounding, so J does not depend on the parameters there and the optimiser had no direction to follow.\n";
    md += family_md;
    md += "\n## Files\n\n- `final_design.toml` (surface tree), `final_design.stl` (open in CAD), the same for the "
          "initial design\n- `history.h5`, `history.csv`: every evaluation\n- `summary.json`\n";
    if (problem.output.vtk) md += "- `vtk/initial/rollout.pvd`, `vtk/final/rollout.pvd`: ParaView (particles + surface)\n";
    if (fs::exists(s.dir / "convergence.png")) md += "\n## Convergence\n\n![convergence](convergence.png)\n";
    if (fs::exists(s.dir / "designs.png"))
      md += "\n## Designs\n\nInitial, intermediate and final designs with the learned rollout's water at the last frame.\n\n"
            "![designs](designs.png)\n";
    if (problem.output.png) {
      md += "\n## Initial vs final (learned model rollouts)\n\n| frame | initial | final |\n|---|---|---|\n";
      for (int f : picture_frames(problem.scene.steps, problem.output.png_frames))
        md += fmt::format("| {} | ![](png/initial_{:04d}.png) | ![](png/final_{:04d}.png) |\n", f, f, f);
    }
    write_file_atomic(s.dir / "report.md", md);
  }
  return s;
}

}  // namespace surfsup::design
