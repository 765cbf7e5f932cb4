#include "design/landscape.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <exception>
#include <fstream>
#include <limits>
#include <mutex>
#include <random>
#include <thread>

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <omp.h>

#include "core/atomic_path.h"
#include "core/cluster.h"
#include "core/error.h"
#include "core/statistics.h"
#include "design/design_space.h"
#include "design/rollout_evaluator.h"
#include "design/run.h"
#include "io/hdf5.h"
#include "io/heat_map.h"
#include "io/plot.h"

namespace surfsup::design {
namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr const char* kSchema = "surfsup.landscape";
constexpr int kVersion = 1;

json num(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }
std::vector<double> to_std(const Eigen::VectorXd& v) { return {v.data(), v.data() + v.size()}; }

double parse_number(const std::string& spec, const std::string& axis, const std::string& s, const char* what) {
  std::size_t used = 0;
  double v = 0;
  try {
    v = std::stod(s, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used == 0 || used != s.size() || !std::isfinite(v))
    fail("--grid '{}': axis '{}': {} '{}' is not a number", spec, axis, what, s);
  return v;
}

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::size_t at = 0;
  while (true) {
    const std::size_t next = s.find(sep, at);
    out.push_back(s.substr(at, next == std::string::npos ? std::string::npos : next - at));
    if (next == std::string::npos) return out;
    at = next + 1;
  }
}

// A section axis's identity for the record: FNV-1a over its direction's bits, so that a resume
// with another through design (or seed) is refused, not mixed.
std::uint64_t direction_hash(const Eigen::VectorXd& d) {
  std::uint64_t h = 1469598103934665603ull;
  for (Eigen::Index i = 0; i < d.size(); ++i) {
    std::uint64_t b = 0;
    std::memcpy(&b, &d[i], sizeof b);
    for (int k = 0; k < 8; ++k) h = (h ^ ((b >> (8 * k)) & 0xffu)) * 1099511628211ull;
  }
  return h;
}

std::string canonical(const std::vector<GridAxis>& axes) {
  std::vector<std::string> parts;
  for (const GridAxis& a : axes)  // shortest round-trip; a section axis names its direction
    parts.push_back(a.section() ? fmt::format("{}={}:{}:{}@{:016x}", a.name, a.first, a.last, a.points, direction_hash(a.direction))
                                : fmt::format("{}={}:{}:{}", a.name, a.first, a.last, a.points));
  return fmt::format("{}", fmt::join(parts, ","));
}

bool better(double a, double b, Sense sense) { return sense == Sense::kMaximize ? a > b : a < b; }

// A point's coordinate on axis a: its parameter's value, or a section axis's t or s.
double axis_value(const std::vector<GridAxis>& axes, const LandscapePoint& q, std::size_t a) {
  return axes[a].section() ? axes[a].value(q.index[a]) : q.theta[axes[a].parameter];
}

std::string point_text(const std::vector<GridAxis>& axes, const LandscapePoint& q) {
  std::vector<std::string> at;
  for (std::size_t a = 0; a < axes.size(); ++a) at.push_back(fmt::format("{} = {:.4g}", axes[a].name, axis_value(axes, q, a)));
  return fmt::format("{}", fmt::join(at, ", "));
}

// One axis "NAME=FIRST:LAST:POINTS" of `spec`: the name and the values, checked (points, order).
GridAxis parse_axis(const std::string& spec, const std::string& part) {
  const auto eq = part.find('=');
  if (eq == std::string::npos || eq == 0) fail("--grid '{}': axis '{}' is not NAME=FIRST:LAST:POINTS", spec, part);
  GridAxis a;
  a.name = part.substr(0, eq);
  const std::vector<std::string> f = split(part.substr(eq + 1), ':');
  if (f.size() != 3) fail("--grid '{}': axis '{}' is not NAME=FIRST:LAST:POINTS", spec, part);
  a.first = parse_number(spec, a.name, f[0], "first value");
  a.last = parse_number(spec, a.name, f[1], "last value");
  std::size_t used = 0;
  long n = 0;
  try {
    n = std::stol(f[2], &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used == 0 || used != f[2].size()) fail("--grid '{}': axis '{}': points '{}' is not an integer", spec, a.name, f[2]);
  if (n < 1 || n > 10000) fail("--grid '{}': axis '{}': {} points (give 1 to 10000)", spec, a.name, n);
  a.points = static_cast<int>(n);
  if (a.first > a.last) fail("--grid '{}': axis '{}': first value {} exceeds last value {}", spec, a.name, a.first, a.last);
  if (a.points == 1 && a.first != a.last)
    fail("--grid '{}': axis '{}': one point needs first = last (got {} and {})", spec, a.name, a.first, a.last);
  return a;
}

}  // namespace

std::vector<GridAxis> parse_grid_spec(const std::string& spec, const Problem& problem) {
  const DesignSpace space(problem.design);
  const std::vector<std::string> names = space.names();
  const Eigen::VectorXd lo = space.theta_lower(), hi = space.theta_upper();
  if (spec.empty()) fail("--grid '': give one or two axes, e.g. {}=lo:hi:n", names.empty() ? "r1" : names[0]);
  std::vector<GridAxis> out;
  for (const std::string& part : split(spec, ',')) {
    GridAxis a = parse_axis(spec, part);
    const auto it = std::find(names.begin(), names.end(), a.name);
    if (it == names.end())
      fail("--grid '{}': '{}' is not a free parameter of {} (free: {})", spec, a.name, problem.file, fmt::join(names, ", "));
    a.parameter = static_cast<int>(it - names.begin());
    for (const GridAxis& b : out)
      if (b.name == a.name) fail("--grid '{}': parameter '{}' is given twice", spec, a.name);
    const int i = a.parameter;
    const double tol = 1e-12 * std::max(1.0, hi[i] - lo[i]);
    if (a.first < lo[i] - tol || a.last > hi[i] + tol)
      fail("--grid '{}': axis '{}': {}..{} is outside the parameter's bounds [{}, {}]", spec, a.name, a.first, a.last, lo[i], hi[i]);
    out.push_back(a);
    if (out.size() > 2) fail("--grid '{}': {} axes (a landscape has one or two)", spec, out.size());
  }
  return out;
}

std::vector<GridAxis> parse_section_spec(const std::string& spec, const Problem& problem, const Eigen::VectorXd& through) {
  const Eigen::VectorXd start = problem.start();
  if (through.size() != start.size())
    fail("--grid '{}': the through design has {} values, {} has {} free parameters", spec, through.size(), problem.file, start.size());
  const Eigen::VectorXd d = through - start;
  if (!d.allFinite() || d.norm() == 0)
    fail("--grid '{}': the through design {} the start of {}: a section needs a direction", spec,
         d.allFinite() ? "equals" : "is not finite against", problem.file);
  if (spec.empty()) fail("--grid '': give t=FIRST:LAST:POINTS (and s=...), e.g. t=-0.5:1.5:9,s=-1:1:5");
  std::vector<GridAxis> out;
  for (const std::string& part : split(spec, ',')) {
    GridAxis a = parse_axis(spec, part);
    const char* want = out.empty() ? "t" : "s";
    if (out.size() >= 2) fail("--grid '{}': {} axes (a section has t and s at most)", spec, out.size() + 1);
    if (a.name != want)
      fail("--grid '{}': axis '{}': a section's axes are t (toward the through design), then s (across it)", spec, a.name);
    a.parameter = -1;
    if (out.empty()) {
      a.direction = d;
    } else {
      // A unit random direction orthogonal to d, scaled to |d|: Box-Muller normals from the
      // problem's seed, then one Gram-Schmidt step (repeated once for rounding).
      std::mt19937_64 rng(static_cast<std::uint64_t>(problem.seed) * 0x9E3779B97F4A7C15ull + 0x5EC7u);
      std::uniform_real_distribution<double> u(0.0, 1.0);
      Eigen::VectorXd e(d.size());
      for (Eigen::Index i = 0; i < e.size(); ++i)
        e[i] = std::sqrt(-2.0 * std::log(1.0 - u(rng))) * std::cos(2.0 * M_PI * u(rng));
      for (int pass = 0; pass < 2; ++pass) e -= (e.dot(d) / d.squaredNorm()) * d;
      if (e.norm() == 0) fail("--grid '{}': a one-parameter design has no direction across t (give t only)", spec);
      a.direction = e * (d.norm() / e.norm());
    }
    out.push_back(a);
  }
  return out;
}

Eigen::VectorXd read_run_design(const fs::path& summary_json, const Problem& problem) {
  json j;
  try {
    std::ifstream in(summary_json);
    if (!in) fail("--through {}: cannot open it", summary_json.string());
    j = json::parse(in);
  } catch (const json::exception& e) {
    fail("--through {}: not a JSON file ({})", summary_json.string(), e.what());
  }
  if (!j.is_object() || !j.contains("final") || !j["final"].is_object() || !j["final"].contains("theta") ||
      !j.contains("parameters"))
    fail("--through {}: not a design run's summary.json (no final.theta and parameters; `surfsup design` writes one)",
         summary_json.string());
  const std::vector<std::string> names = DesignSpace(problem.design).names();
  try {
    const auto theta = j["final"]["theta"].get<std::vector<double>>();
    const auto params = j["parameters"];
    std::vector<std::string> got;
    for (const json& p : params) got.push_back(p.is_object() ? p.at("name").get<std::string>() : p.get<std::string>());
    if (got != names || theta.size() != names.size())
      fail("--through {}: its parameters ({}) are not the free parameters of {} ({})", summary_json.string(),
           fmt::join(got, ", "), problem.file, fmt::join(names, ", "));
    return Eigen::Map<const Eigen::VectorXd>(theta.data(), static_cast<Eigen::Index>(theta.size()));
  } catch (const json::exception& e) {
    fail("--through {}: final.theta or parameters malformed ({})", summary_json.string(), e.what());
  }
}

namespace {

struct Record {
  std::vector<LandscapePoint> points;
};

// The record file of this process: landscape.h5, or landscape.rank<r>.h5 for rank r of an MPI job
// (core/cluster.h), whose points rank 0 merges into landscape.h5 at the end.
fs::path record_path(const fs::path& dir) {
  return cluster::size() > 1 ? dir / fmt::format("landscape.rank{}.h5", cluster::rank()) : dir / "landscape.h5";
}

// Rank files left by an MPI job that was stopped before it merged them.
std::vector<fs::path> rank_records(const fs::path& dir) {
  std::vector<fs::path> out;
  if (!fs::is_directory(dir)) return out;
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string n = e.path().filename().string();
    if (n.starts_with("landscape.rank") && n.ends_with(".h5")) out.push_back(e.path());
  }
  std::sort(out.begin(), out.end());
  return out;
}

double from_num(const json& j) { return j.is_null() ? kNaN : j.get<double>(); }
json nums(const Eigen::VectorXd& v) {
  json a = json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i) a.push_back(num(v[i]));
  return a;
}
json nums(const std::vector<double>& v) {
  json a = json::array();
  for (double x : v) a.push_back(num(x));
  return a;
}

// A computed point's results for gathering them from the rank that computed it (theta, index and
// feasibility are the same on every rank). Doubles round-trip exactly; NaN travels as null.
json point_to_json(std::size_t p, const LandscapePoint& q) {
  return {{"p", p}, {"model_done", q.model_done}, {"sph_done", q.sph_done}, {"model_status", q.model_status},
          {"sph_status", q.sph_status}, {"model_J", num(q.model_J)}, {"sph_J", num(q.sph_J)}, {"sph_J_stderr", num(q.sph_J_stderr)},
          {"model_grad", nums(q.model_grad)}, {"model_fd", nums(q.model_fd)}, {"model_metrics", nums(q.model_metrics)},
          {"sph_metrics", nums(q.sph_metrics)}, {"model_seconds", q.model_seconds}, {"sph_seconds", q.sph_seconds}};
}

void point_from_json(const json& j, LandscapePoint& q) {
  q.model_done = j.at("model_done").get<bool>();
  q.sph_done = j.at("sph_done").get<bool>();
  q.model_status = j.at("model_status").get<std::string>();
  q.sph_status = j.at("sph_status").get<std::string>();
  q.model_J = from_num(j.at("model_J"));
  q.sph_J = from_num(j.at("sph_J"));
  q.sph_J_stderr = from_num(j.at("sph_J_stderr"));
  const auto vec = [](const json& a, Eigen::VectorXd& v) {
    v.resize(static_cast<Eigen::Index>(a.size()));
    for (std::size_t i = 0; i < a.size(); ++i) v[static_cast<Eigen::Index>(i)] = from_num(a[i]);
  };
  vec(j.at("model_grad"), q.model_grad);
  vec(j.at("model_fd"), q.model_fd);
  const auto list = [](const json& a, std::vector<double>& v) {
    v.clear();
    for (const json& x : a) v.push_back(from_num(x));
  };
  list(j.at("model_metrics"), q.model_metrics);
  list(j.at("sph_metrics"), q.sph_metrics);
  q.model_seconds = j.at("model_seconds").get<double>();
  q.sph_seconds = j.at("sph_seconds").get<double>();
}

void write_record(const fs::path& h5, const Problem& problem, const std::vector<GridAxis>& axes,
                  const std::vector<std::string>& metric_names, const std::vector<LandscapePoint>& pts, double fd_step) {
  const auto P = static_cast<Eigen::Index>(pts.size());
  const auto A = static_cast<Eigen::Index>(axes.size());
  const auto M = static_cast<Eigen::Index>(metric_names.size());
  const Eigen::Index D = pts.empty() ? 0 : pts[0].theta.size();
  Eigen::MatrixXd theta(P, D), grad(P, A), fd(P, A), mm(P, std::max<Eigen::Index>(M, 1)), sm(P, std::max<Eigen::Index>(M, 1));
  Eigen::VectorXd mJ(P), sJ(P), sE(P), mt(P), st(P);
  Eigen::VectorXi feasible(P), mdone(P), sdone(P);
  std::vector<std::string> mstat, sstat;
  mm.setConstant(kNaN);
  sm.setConstant(kNaN);
  for (Eigen::Index p = 0; p < P; ++p) {
    const LandscapePoint& q = pts[static_cast<std::size_t>(p)];
    theta.row(p) = q.theta.transpose();
    grad.row(p) = q.model_grad.transpose();
    fd.row(p) = q.model_fd.transpose();
    for (Eigen::Index k = 0; k < M; ++k) {
      if (static_cast<std::size_t>(k) < q.model_metrics.size()) mm(p, k) = q.model_metrics[static_cast<std::size_t>(k)];
      if (static_cast<std::size_t>(k) < q.sph_metrics.size()) sm(p, k) = q.sph_metrics[static_cast<std::size_t>(k)];
    }
    mJ[p] = q.model_J;
    sJ[p] = q.sph_J;
    sE[p] = q.sph_J_stderr;
    mt[p] = q.model_seconds;
    st[p] = q.sph_seconds;
    feasible[p] = q.feasible;
    mdone[p] = q.model_done;
    sdone[p] = q.sph_done;
    mstat.push_back(q.model_status);
    sstat.push_back(q.sph_status);
  }
  std::lock_guard<std::mutex> lock(hdf5_mutex());
  io::H5File f = io::H5File::create(h5, kSchema, kVersion);
  f.set_attr("problem_text", problem.text);
  f.set_attr("grid", canonical(axes));
  f.set_attr("fd_step", fd_step);
  f.set_attr("sense", std::string(to_string(problem.objective.sense)));
  f.set_attr("metrics", fmt::format("{}", fmt::join(metric_names, "\n")));
  f.write("theta", theta);
  f.write("feasible", feasible);
  f.write("model_done", mdone);
  f.write("sph_done", sdone);
  f.write("model_J", mJ);
  f.write("model_grad", grad);
  f.write("model_fd", fd);
  f.write("model_metrics", mm);
  f.write("sph_J", sJ);
  f.write("sph_J_stderr", sE);
  f.write("sph_metrics", sm);
  f.write("model_seconds", mt);
  f.write("sph_seconds", st);
  f.write_string("model_status", fmt::format("{}", fmt::join(mstat, "\n")));
  f.write_string("sph_status", fmt::format("{}", fmt::join(sstat, "\n")));
  f.commit();
}

// Copies the recorded points of an earlier run into `pts` (same problem text and grid, else Error).
int read_record(const fs::path& h5, const Problem& problem, const std::vector<GridAxis>& axes, double fd_step,
                std::vector<LandscapePoint>& pts) {
  std::lock_guard<std::mutex> lock(hdf5_mutex());
  const io::H5File f = io::H5File::open(h5, kSchema, kVersion);
  if (f.get_attr<std::string>("problem_text") != problem.text)
    fail("--resume: {} was written for a different problem text than {} (start afresh without --resume)", h5.string(), problem.file);
  if (f.get_attr<std::string>("grid") != canonical(axes))
    fail("--resume: {} holds the grid {}, not {} (start afresh without --resume)", h5.string(),
         f.get_attr<std::string>("grid"), canonical(axes));
  const bool same_fd = f.get_attr<double>("fd_step") == fd_step;
  const auto theta = f.read<Eigen::MatrixXd>("theta");
  const auto mdone = f.read<Eigen::VectorXi>("model_done"), sdone = f.read<Eigen::VectorXi>("sph_done");
  const auto mJ = f.read<Eigen::VectorXd>("model_J"), sJ = f.read<Eigen::VectorXd>("sph_J");
  const auto grad = f.read<Eigen::MatrixXd>("model_grad"), fd = f.read<Eigen::MatrixXd>("model_fd");
  const auto mm = f.read<Eigen::MatrixXd>("model_metrics"), sm = f.read<Eigen::MatrixXd>("sph_metrics");
  const auto mt = f.read<Eigen::VectorXd>("model_seconds"), st = f.read<Eigen::VectorXd>("sph_seconds");
  // Records written before the thirty-first session have no standard errors.
  const Eigen::VectorXd sE = f.has("sph_J_stderr") ? f.read<Eigen::VectorXd>("sph_J_stderr") : Eigen::VectorXd::Constant(sJ.size(), kNaN);
  const std::vector<std::string> mstat = split(f.read_string("model_status"), '\n'), sstat = split(f.read_string("sph_status"), '\n');
  if (theta.rows() != static_cast<Eigen::Index>(pts.size()) || mstat.size() != pts.size() || sstat.size() != pts.size())
    fail("--resume: {} holds {} points, the grid has {}", h5.string(), theta.rows(), pts.size());
  int taken = 0;
  for (std::size_t p = 0; p < pts.size(); ++p) {
    LandscapePoint& q = pts[p];
    const auto i = static_cast<Eigen::Index>(p);
    if (!q.feasible || theta.row(i) != q.theta.transpose()) continue;
    bool any = false;
    if (mdone[i] && same_fd) {
      q.model_done = true;
      q.model_status = mstat[p];
      q.model_J = mJ[i];
      q.model_grad = grad.row(i).transpose();
      q.model_fd = fd.row(i).transpose();
      for (std::size_t k = 0; k < q.model_metrics.size(); ++k) q.model_metrics[k] = mm(i, static_cast<Eigen::Index>(k));
      q.model_seconds = mt[i];
      any = true;
    }
    if (sdone[i]) {
      q.sph_done = true;
      q.sph_status = sstat[p];
      q.sph_J = sJ[i];
      q.sph_J_stderr = sE[i];
      for (std::size_t k = 0; k < q.sph_metrics.size(); ++k) q.sph_metrics[k] = sm(i, static_cast<Eigen::Index>(k));
      q.sph_seconds = st[i];
      any = true;
    }
    taken += any;
  }
  return taken;
}

// A metric's values over the grid as a heat map (2 axes) or a line plot (1 axis).
io::Image picture(const std::vector<GridAxis>& axes, const std::vector<LandscapePoint>& pts, bool sph, int metric,
                  const std::string& label, const std::vector<std::array<double, 2>>& arrows,
                  const std::vector<io::HeatMap::Outline>& outlines) {
  const auto value = [&](const LandscapePoint& q) {
    if (metric < 0) return sph ? q.sph_J : q.model_J;
    const auto& v = sph ? q.sph_metrics : q.model_metrics;
    return v[static_cast<std::size_t>(metric)];
  };
  io::HeatMap m;
  const GridAxis& ax = axes[0];
  const GridAxis& ay = axes.size() > 1 ? axes[1] : axes[0];
  m.nx = ax.points;
  m.ny = axes.size() > 1 ? ay.points : 1;
  m.values.assign(static_cast<std::size_t>(m.nx * m.ny), kNaN);
  if (!arrows.empty()) m.arrows.assign(m.values.size(), {kNaN, kNaN});
  for (std::size_t p = 0; p < pts.size(); ++p) {
    const int ix = pts[p].index[0], iy = axes.size() > 1 ? pts[p].index[1] : 0;
    const auto c = static_cast<std::size_t>(iy * m.nx + ix);
    m.values[c] = value(pts[p]);
    if (!arrows.empty()) m.arrows[c] = arrows[p];
  }
  for (const auto& o : outlines) {
    const int ix = pts[static_cast<std::size_t>(o.cell)].index[0];
    const int iy = axes.size() > 1 ? pts[static_cast<std::size_t>(o.cell)].index[1] : 0;
    m.outlines.push_back({iy * m.nx + ix, o.color});
  }
  m.x_lo = ax.first;
  m.x_hi = ax.last;
  m.y_lo = ay.first;
  m.y_hi = ay.last;
  m.title = fmt::format("{} ({})", label, sph ? "SPH" : "learned model");
  m.x_label = ax.name;
  m.y_label = axes.size() > 1 ? ay.name : "";
  m.value_label = label;
  return io::heat_map(m);
}

io::Image line_picture(const GridAxis& ax, const std::vector<LandscapePoint>& pts, bool with_sph, int metric,
                       const std::string& label, double spacing) {
  io::PlotSeries model{"learned model", {}, {}, {31, 119, 180}, true, true};
  io::PlotSeries sph{"SPH", {}, {}, {214, 39, 40}, true, true};
  for (const LandscapePoint& q : pts) {
    const double x = ax.value(q.index[0]);
    model.x.push_back(x);
    model.y.push_back(metric < 0 ? q.model_J : q.model_metrics[static_cast<std::size_t>(metric)]);
    if (with_sph) {
      sph.x.push_back(x);
      sph.y.push_back(metric < 0 ? q.sph_J : q.sph_metrics[static_cast<std::size_t>(metric)]);
    }
  }
  // Each tangent spans +-0.4 spacing, shortened so that it rises or falls at most half the span
  // of the plotted values: a chaotic rollout's adjoint (1e3-1e7 times the design-scale slope) then
  // shows as a short steep stroke with its sign, instead of stretching the y axis over the curves.
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (const io::PlotSeries* s : {&model, &sph}) {
    for (const double v : s->y) {
      if (!std::isfinite(v)) continue;
      lo = std::min(lo, v);
      hi = std::max(hi, v);
    }
  }
  // (A flat curve: a tenth of its magnitude, the axis's own scale then.)
  const double rise = hi > lo ? 0.5 * (hi - lo) : 0.1 * std::max(std::abs(hi), 1e-12);
  std::vector<io::PlotSeries> tangents;
  for (std::size_t i = 0; metric < 0 && i < pts.size(); ++i) {
    const LandscapePoint& q = pts[i];
    const double x = model.x[i], mv = model.y[i];
    if (q.model_grad.size() == 0 || !std::isfinite(q.model_grad[0]) || !std::isfinite(mv)) continue;
    const double g = q.model_grad[0];
    const double h = std::abs(g) * 0.4 * spacing > rise ? rise / std::abs(g) : 0.4 * spacing;
    tangents.push_back({"", {x - h, x + h}, {mv - h * g, mv + h * g}, {120, 120, 120}, true, false});
  }
  std::vector<io::PlotSeries> all{model};
  if (with_sph) all.push_back(sph);
  all.insert(all.end(), tangents.begin(), tangents.end());
  io::PlotOptions o;
  o.title = metric < 0 ? fmt::format("{} (grey: the adjoint's tangents)", label) : label;
  o.x_label = ax.name;
  o.y_label = label;
  return io::line_plot(all, o);
}

}  // namespace

LandscapeSummary run_landscape(const Problem& problem, const model::Model<float>& model,
                               const std::vector<GridAxis>& axes, const LandscapeOptions& options) {
  if (axes.empty() || axes.size() > 2) fail("landscape: {} axes (give one or two)", axes.size());
  if (options.dir.empty()) fail("landscape: no output folder");
  check_against_model(problem, model.config());
  LandscapeSummary s;
  s.axes = axes;
  for (const auto& [name, t] : problem.output.metrics) s.metric_names.push_back(name);
  const DesignSpace space(problem.design);
  const std::vector<std::string> names = space.names();
  const Eigen::VectorXd lo = space.theta_lower(), hi = space.theta_upper();
  const auto A = static_cast<Eigen::Index>(axes.size());

  // The grid, the last axis fastest.
  const int n0 = axes[0].points, n1 = axes.size() > 1 ? axes[1].points : 1;
  for (int i = 0; i < n0; ++i)
    for (int j = 0; j < n1; ++j) {
      LandscapePoint q;
      q.index = axes.size() > 1 ? std::vector<int>{i, j} : std::vector<int>{i};
      q.theta = problem.start();
      for (std::size_t a = 0; a < axes.size(); ++a) {
        if (axes[a].section())
          q.theta += axes[a].value(q.index[a]) * axes[a].direction;
        else
          q.theta[axes[a].parameter] = axes[a].value(q.index[a]);
      }
      q.model_J = q.sph_J = kNaN;
      q.model_grad = q.model_fd = Eigen::VectorXd::Constant(A, kNaN);
      q.model_metrics.assign(s.metric_names.size(), kNaN);
      q.sph_metrics.assign(s.metric_names.size(), kNaN);
      q.feasible = space.violation(q.theta) <= 1e-12;
      if (q.feasible) {
        try {
          space.apply(q.theta, *problem.design.make_surface());
        } catch (const Error&) {
          q.feasible = false;
        }
      }
      if (!q.feasible) q.model_status = q.sph_status = "infeasible";
      s.points.push_back(std::move(q));
    }
  fs::create_directories(options.dir);
  const fs::path h5 = options.dir / "landscape.h5";
  if (options.resume) {
    // landscape.h5 and the rank records of an MPI job stopped before it merged them, in any
    // number of ranks (every rank reads them alike, before any rank writes: the barrier below).
    std::vector<fs::path> records = rank_records(options.dir);
    if (fs::exists(h5)) records.insert(records.begin(), h5);
    if (records.empty()) fail("--resume: {} does not exist (nothing to resume)", h5.string());
    for (const fs::path& r : records) read_record(r, problem, axes, options.fd_step, s.points);
    s.resumed = static_cast<int>(std::count_if(s.points.begin(), s.points.end(),
                                               [](const LandscapePoint& q) { return q.model_done || q.sph_done; }));
  }
  cluster::barrier();
  if (cluster::is_root()) write_file_atomic(options.dir / "problem.toml", problem.text);

  // Points still to compute (model, and SPH if asked); under MPI this rank's share of them.
  std::vector<std::size_t> pending;
  std::size_t all_pending = 0;
  for (std::size_t p = 0; p < s.points.size(); ++p)
    if (s.points[p].feasible && (!s.points[p].model_done || (options.sph && !s.points[p].sph_done)))
      if (cluster::owns(all_pending++)) pending.push_back(p);
  if (options.verbose)
    fmt::print(stderr, "landscape: {} points ({} feasible), {} to compute{}{}\n", s.points.size(),
               std::count_if(s.points.begin(), s.points.end(), [](const auto& q) { return q.feasible; }), pending.size(),
               options.sph ? ", model and SPH" : ", model only", s.resumed ? fmt::format(" ({} resumed)", s.resumed) : "");

  std::mutex mutex;  // guards s.points, the record files and the log
  std::atomic<std::size_t> next{0};
  std::atomic<int> finished{0};
  std::exception_ptr error;
  const auto t0 = std::chrono::steady_clock::now();
  const int workers = std::max(1, std::min<int>(options.workers, static_cast<int>(pending.size())));
  std::atomic<bool> stopped{false};  // by the progress callback
  const auto stop = [&] { return stopped.load() || (options.interrupt && options.interrupt->load()); };
  const auto work = [&] {
    if (workers > 1) omp_set_num_threads(1);
    try {
      RolloutEvaluator<float> ev(problem, model);
      while (!stop()) {
        const std::size_t k = next++;
        if (k >= pending.size()) return;
        LandscapePoint q;
        {
          std::lock_guard<std::mutex> lock(mutex);
          q = s.points[pending[k]];
        }
        if (!q.model_done) {
          const auto ts = std::chrono::steady_clock::now();
          const EvaluatorResult r = ev.evaluate(q.theta, true);
          q.model_status = to_string(r.status);
          if (r.status == EvalStatus::kOk) {
            q.model_J = r.value;
            for (Eigen::Index a = 0; a < A; ++a) {
              const GridAxis& g = axes[static_cast<std::size_t>(a)];
              q.model_grad[a] = g.section() ? r.grad.dot(g.direction) : r.grad[g.parameter];
            }
            if (!s.metric_names.empty()) q.model_metrics = ev.metrics_at(q.theta);
          } else if (!r.message.empty()) {
            q.model_status += ": " + r.message;
          }
          if (options.fd_step > 0 && r.status == EvalStatus::kOk)
            for (Eigen::Index a = 0; a < A; ++a) {
              const GridAxis& g = axes[static_cast<std::size_t>(a)];
              const double h = options.fd_step * (g.section() ? (g.last > g.first ? g.last - g.first : 1.0)
                                                              : hi[g.parameter] - lo[g.parameter]);
              const Eigen::VectorXd step = g.section() ? Eigen::VectorXd(h * g.direction)
                                                       : Eigen::VectorXd(h * Eigen::VectorXd::Unit(q.theta.size(), g.parameter));
              const Eigen::VectorXd tp = q.theta + step, tm = q.theta - step;
              const EvaluatorResult rp = ev.evaluate(tp, false), rm = ev.evaluate(tm, false);
              if (rp.status == EvalStatus::kOk && rm.status == EvalStatus::kOk) q.model_fd[a] = (rp.value - rm.value) / (2 * h);
            }
          q.model_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - ts).count();
          q.model_done = true;
        }
        if (options.sph && !q.sph_done) {
          const auto ts = std::chrono::steady_clock::now();
          const SphEvaluation e = sph_objective(problem, q.theta);
          q.sph_status = e.status;
          q.sph_J = e.J;
          q.sph_J_stderr = e.J_stderr;
          q.sph_metrics = e.metrics;
          q.sph_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - ts).count();
          q.sph_done = true;
        }
        std::lock_guard<std::mutex> lock(mutex);
        s.points[pending[k]] = q;
        ++s.evaluated;
        write_record(record_path(options.dir), problem, axes, s.metric_names, s.points, options.fd_step);
        const int done = ++finished;
        if (options.verbose) {
          const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
          fmt::print(stderr, "landscape: {}/{} ({}): model J = {:.6g} [{}, {:.1f} s]", done, pending.size(), point_text(axes, q),
                     q.model_J, q.model_status, q.model_seconds);
          if (options.sph) fmt::print(stderr, ", SPH J = {:.6g} [{}, {:.1f} s]", q.sph_J, q.sph_status, q.sph_seconds);
          fmt::print(stderr, "; {:.0f} s, ETA {:.0f} s\n", el, el / done * (static_cast<double>(pending.size()) - done));
        }
        if (options.progress && !options.progress(q)) stopped = true;
      }
    } catch (...) {
      std::lock_guard<std::mutex> lock(mutex);
      if (!error) error = std::current_exception();
      next = pending.size();
    }
  };
  {
    std::vector<std::thread> pool;
    for (int w = 0; w < workers && !pending.empty(); ++w) pool.emplace_back(work);
    for (auto& t : pool) t.join();
  }
  if (error) std::rethrow_exception(error);  // under MPI main() stops every rank
  if (cluster::size() > 1) {
    json part = json::array();
    for (std::size_t p : pending)
      if (s.points[p].model_done || s.points[p].sph_done) part.push_back(point_to_json(p, s.points[p]));
    for (const std::string& text : cluster::allgather(part.dump()))
      for (const json& j : json::parse(text)) point_from_json(j, s.points[j.at("p").get<std::size_t>()]);
    s.evaluated = static_cast<int>(cluster::sum(s.evaluated));  // points computed in this call, all ranks
    if (!cluster::is_root()) return s;  // rank 0 writes the merged record and the outputs
  }
  write_record(h5, problem, axes, s.metric_names, s.points, options.fd_step);
  for (const fs::path& r : rank_records(options.dir)) fs::remove(r);  // merged into landscape.h5
  s.files = {"problem.toml", "landscape.h5"};
  s.complete = std::all_of(s.points.begin(), s.points.end(),
                           [&](const LandscapePoint& q) { return !q.feasible || (q.model_done && (!options.sph || q.sph_done)); });

  // ---- statistics --------------------------------------------------------------------------
  const Sense sense = problem.objective.sense;
  const bool with_sph = std::any_of(s.points.begin(), s.points.end(), [](const auto& q) { return q.sph_done; });
  const auto correlation = [&](int metric) {
    std::vector<double> a, b;
    for (const LandscapePoint& q : s.points) {
      const double m = metric < 0 ? q.model_J : q.model_metrics[static_cast<std::size_t>(metric)];
      const double t = metric < 0 ? q.sph_J : q.sph_metrics[static_cast<std::size_t>(metric)];
      if (std::isfinite(m) && std::isfinite(t)) {
        a.push_back(m);
        b.push_back(t);
      }
    }
    return spearman(a, b);
  };
  s.rank_correlation = correlation(-1);
  for (std::size_t k = 0; k < s.metric_names.size(); ++k) s.metric_rank_correlations.push_back(correlation(static_cast<int>(k)));
  for (std::size_t p = 0; p < s.points.size(); ++p) {
    const LandscapePoint& q = s.points[p];
    if (std::isfinite(q.model_J) && (s.model_best < 0 || better(q.model_J, s.points[static_cast<std::size_t>(s.model_best)].model_J, sense)))
      s.model_best = static_cast<int>(p);
    if (std::isfinite(q.sph_J) && (s.sph_best < 0 || better(q.sph_J, s.points[static_cast<std::size_t>(s.sph_best)].sph_J, sense)))
      s.sph_best = static_cast<int>(p);
    s.sph_ranked += std::isfinite(q.sph_J);
  }
  // A value's rank among the SPH values (1 = best), 0 for a value SPH does not have.
  const auto sph_rank = [&](double v) {
    if (!std::isfinite(v)) return 0;
    int rank = 1;
    for (const LandscapePoint& q : s.points)
      if (std::isfinite(q.sph_J) && better(q.sph_J, v, sense)) ++rank;
    return rank;
  };
  // The rank of point p counting only the points better than it by more than twice the standard
  // error of the difference; 0 where p or a point that might count has no standard error.
  const auto resolved_rank = [&](int p) {
    if (p < 0) return 0;
    const LandscapePoint& a = s.points[static_cast<std::size_t>(p)];
    if (!std::isfinite(a.sph_J) || !std::isfinite(a.sph_J_stderr)) return 0;
    int rank = 1;
    for (const LandscapePoint& q : s.points) {
      if (!std::isfinite(q.sph_J) || !better(q.sph_J, a.sph_J, sense)) continue;
      if (!std::isfinite(q.sph_J_stderr)) return 0;
      rank += std::abs(q.sph_J - a.sph_J) > 2.0 * std::hypot(q.sph_J_stderr, a.sph_J_stderr);
    }
    return rank;
  };
  s.sph_at_model_best = s.model_best >= 0 ? s.points[static_cast<std::size_t>(s.model_best)].sph_J : kNaN;
  s.sph_rank_of_model_best = sph_rank(s.sph_at_model_best);
  s.sph_resolved_rank_of_model_best = resolved_rank(s.model_best);
  const bool section = axes[0].section();
  if (section)
    for (std::size_t p = 0; p < s.points.size(); ++p) {
      const LandscapePoint& q = s.points[p];
      bool at = std::abs(axis_value(axes, q, 0) - 1.0) < 1e-9;
      if (axes.size() > 1) at = at && std::abs(axis_value(axes, q, 1)) < 1e-9;
      if (at) s.through_point = static_cast<int>(p);
    }
  if (s.through_point >= 0) s.sph_rank_of_through = sph_rank(s.points[static_cast<std::size_t>(s.through_point)].sph_J);
  s.sph_resolved_rank_of_through = resolved_rank(s.through_point);
  int agree = 0;
  for (const LandscapePoint& q : s.points)
    for (Eigen::Index a = 0; a < A; ++a)
      if (std::isfinite(q.model_grad[a]) && std::isfinite(q.model_fd[a]) && q.model_fd[a] != 0) {
        ++s.gradient_sign_pairs;
        agree += (q.model_grad[a] > 0) == (q.model_fd[a] > 0);
      }
  s.gradient_sign_agreement = s.gradient_sign_pairs ? static_cast<double>(agree) / s.gradient_sign_pairs : kNaN;

  // ---- CSV ---------------------------------------------------------------------------------
  std::string csv = "point";
  for (const auto& n : names) csv += "," + n;
  csv += ",feasible,model_status,model_J";
  for (const GridAxis& g : axes) csv += ",model_dJ_d" + g.name;
  for (const GridAxis& g : axes) csv += ",model_fd_d" + g.name;
  for (const auto& n : s.metric_names) csv += ",model_" + n;
  csv += ",sph_status,sph_J,sph_J_stderr";
  for (const auto& n : s.metric_names) csv += ",sph_" + n;
  csv += ",model_seconds,sph_seconds\n";
  const auto quoted = [](std::string t) {
    for (char& c : t)
      if (c == '"' || c == '\n') c = '\'';
    return "\"" + t + "\"";
  };
  for (std::size_t p = 0; p < s.points.size(); ++p) {
    const LandscapePoint& q = s.points[p];
    csv += fmt::format("{}", p);
    for (Eigen::Index i = 0; i < q.theta.size(); ++i) csv += fmt::format(",{:.17g}", q.theta[i]);
    csv += fmt::format(",{},{},{:.17g}", q.feasible ? 1 : 0, quoted(q.model_status), q.model_J);
    for (Eigen::Index a = 0; a < A; ++a) csv += fmt::format(",{:.17g}", q.model_grad[a]);
    for (Eigen::Index a = 0; a < A; ++a) csv += fmt::format(",{:.17g}", q.model_fd[a]);
    for (double v : q.model_metrics) csv += fmt::format(",{:.17g}", v);
    csv += fmt::format(",{},{:.17g},{:.17g}", quoted(q.sph_status), q.sph_J, q.sph_J_stderr);
    for (double v : q.sph_metrics) csv += fmt::format(",{:.17g}", v);
    csv += fmt::format(",{:.3f},{:.3f}\n", q.model_seconds, q.sph_seconds);
  }
  write_file_atomic(options.dir / "landscape.csv", csv);
  s.files.push_back("landscape.csv");

  // ---- pictures ----------------------------------------------------------------------------
  std::vector<std::string> pictures;
  try {
    const double dir = sense == Sense::kMaximize ? 1.0 : -1.0;
    std::vector<io::HeatMap::Outline> outlines;
    if (s.model_best >= 0) outlines.push_back({s.model_best, {214, 39, 40}});
    if (s.sph_best >= 0) outlines.push_back({s.sph_best, {255, 160, 0}});
    for (int metric = -1; metric < static_cast<int>(s.metric_names.size()); ++metric) {
      const std::string label = metric < 0 ? "J" : s.metric_names[static_cast<std::size_t>(metric)];
      const std::string file = metric < 0 ? "landscape.png" : fmt::format("metric_{}.png", label);
      io::Image img;
      if (axes.size() == 2) {
        std::vector<std::array<double, 2>> arrows;
        if (metric < 0)
          for (const LandscapePoint& q : s.points) {
            // In cell units: dJ/dtheta times the cell size, so that the arrow shows the step that
            // raises J (or lowers it when minimising) on the picture's own axes.
            const double c0 = axes[0].points > 1 ? (axes[0].last - axes[0].first) / (axes[0].points - 1) : 1.0;
            const double c1 = axes[1].points > 1 ? (axes[1].last - axes[1].first) / (axes[1].points - 1) : 1.0;
            arrows.push_back({dir * q.model_grad[0] * c0, dir * q.model_grad[1] * c1});
          }
        std::vector<io::Image> panels{picture(axes, s.points, false, metric, label, arrows, outlines)};
        if (with_sph) panels.push_back(picture(axes, s.points, true, metric, label, {}, outlines));
        img = io::side_by_side(panels);
      } else {
        const double spacing = axes[0].points > 1 ? (axes[0].last - axes[0].first) / (axes[0].points - 1) : 0.0;
        img = line_picture(axes[0], s.points, with_sph, metric, label, spacing);
      }
      io::write_png(options.dir / file, img);
      pictures.push_back(file);
      s.files.push_back(file);
    }
  } catch (const Error& e) {
    if (options.verbose) fmt::print(stderr, "landscape: no pictures: {}\n", e.what());
  }

  // ---- report ------------------------------------------------------------------------------
  const auto theta_text = [&](int p) { return point_text(axes, s.points[static_cast<std::size_t>(p)]); };
  const std::string where = section ? "theta = start + t (through - start) + s e, e a random direction orthogonal to "
                                      "(through - start) of the same length (the problem's seed); t = 1, s = 0 is the through design"
                                    : "the other parameters at their start values";
  std::string md = fmt::format("# Landscape: {}\n\nProblem `{}` ({} J), grid `{}`: {} points, {} feasible; {}. Model: `{}`.{}\n\n",
                               problem.name, problem.file, to_string(sense), canonical(axes), s.points.size(),
                               std::count_if(s.points.begin(), s.points.end(), [](const auto& q) { return q.feasible; }), where,
                               problem.checkpoint.string(), s.complete ? "" : " **Incomplete** (interrupted: continue with --resume).");
  if (problem.scene.ensemble > 1)
    md += fmt::format("Ensemble: every value is the mean over {} copies of the initial state (jitter {:.3g} m).\n\n",
                      problem.scene.ensemble, problem.scene.ensemble_jitter);
  const auto f3 = [](double v) { return std::isfinite(v) ? fmt::format("{:.3f}", v) : std::string("-"); };
  const auto g6 = [](double v) { return std::isfinite(v) ? fmt::format("{:.6g}", v) : std::string("-"); };
  md += "| quantity | rank correlation model vs SPH |\n|---|---|\n";
  md += fmt::format("| J (objective) | {} |\n", f3(s.rank_correlation));
  for (std::size_t k = 0; k < s.metric_names.size(); ++k)
    md += fmt::format("| {} | {} |\n", s.metric_names[k], f3(s.metric_rank_correlations[k]));
  md += "\n";
  if (s.model_best >= 0)
    md += fmt::format("The model's best point: {} (model J {}).\n", theta_text(s.model_best),
                      g6(s.points[static_cast<std::size_t>(s.model_best)].model_J));
  // The resolved rank's clause for the report; empty where it is unknown (one copy).
  const auto resolved = [](int rank) {
    return rank > 0 ? fmt::format(" ({} counting only the points better by more than twice the standard error of the "
                                  "difference, from the ensemble's copies)", rank)
                    : std::string();
  };
  const auto sph_text = [&](int p) {
    const LandscapePoint& q = s.points[static_cast<std::size_t>(p)];
    return std::isfinite(q.sph_J) ? with_stderr(q.sph_J, q.sph_J_stderr) : g6(q.sph_J);
  };
  if (s.sph_best >= 0)
    md += fmt::format("SPH's best point: {} (SPH J {}). SPH at the model's best point: {}, rank {} of {} SPH values{}.\n",
                      theta_text(s.sph_best), sph_text(s.sph_best), s.model_best >= 0 ? sph_text(s.model_best) : g6(kNaN),
                      s.sph_rank_of_model_best, s.sph_ranked, resolved(s.sph_resolved_rank_of_model_best));
  if (s.through_point >= 0)
    md += fmt::format("The through design ({}): model J {}, SPH J {}, rank {} of {} SPH values{}.\n", theta_text(s.through_point),
                      g6(s.points[static_cast<std::size_t>(s.through_point)].model_J), sph_text(s.through_point),
                      s.sph_rank_of_through, s.sph_ranked, resolved(s.sph_resolved_rank_of_through));
  if (s.gradient_sign_pairs > 0)
    md += fmt::format("\nGradient signs: the adjoint's dJ/d{} has the sign of the central difference at +-{:g} of {} "
                      "in {} of {} (point, {}) pairs ({:.1f} %).\n",
                      section ? "t, dJ/ds" : "theta", options.fd_step, section ? "each axis's span" : "the parameter's range",
                      agree, s.gradient_sign_pairs, section ? "axis" : "parameter", 100.0 * s.gradient_sign_agreement);
  for (const auto& p : pictures) md += fmt::format("\n![{}]({})\n", p, p);
  if (axes.size() == 2 && !pictures.empty())
    md += "\nArrows: the model's adjoint gradient, the direction that improves J, in cell units; red outline: the "
          "model's best point, orange: SPH's.\n";
  md += "\n| point |";
  for (const GridAxis& g : axes) md += fmt::format(" {} |", g.name);
  md += " model J |";
  for (const GridAxis& g : axes) md += fmt::format(" dJ/d{} |", g.name);
  if (options.fd_step > 0)
    for (const GridAxis& g : axes) md += fmt::format(" FD d{} |", g.name);
  md += " SPH J |";
  for (const auto& n : s.metric_names) md += fmt::format(" {} model | {} SPH |", n, n);
  md += " status |\n|";
  const std::size_t cols = 3 + axes.size() * (options.fd_step > 0 ? 2 : 1) + axes.size() + 2 * s.metric_names.size() + 1;
  for (std::size_t c = 0; c < cols; ++c) md += "---|";
  md += "\n";
  for (std::size_t p = 0; p < s.points.size(); ++p) {
    const LandscapePoint& q = s.points[p];
    md += fmt::format("| {} |", p);
    for (std::size_t a = 0; a < axes.size(); ++a) md += fmt::format(" {:.4g} |", axis_value(axes, q, a));
    md += fmt::format(" {} |", g6(q.model_J));
    for (Eigen::Index a = 0; a < A; ++a) md += fmt::format(" {} |", g6(q.model_grad[a]));
    if (options.fd_step > 0)
      for (Eigen::Index a = 0; a < A; ++a) md += fmt::format(" {} |", g6(q.model_fd[a]));
    md += fmt::format(" {} |", sph_text(static_cast<int>(p)));
    for (std::size_t k = 0; k < s.metric_names.size(); ++k) md += fmt::format(" {} | {} |", g6(q.model_metrics[k]), g6(q.sph_metrics[k]));
    std::string status = q.model_status;
    if (q.sph_done && q.sph_status != "ok") status += "; SPH: " + q.sph_status;
    for (char& c : status)
      if (c == '|' || c == '\n') c = ' ';
    md += fmt::format(" {} |\n", status);
  }
  write_file_atomic(options.dir / "landscape.md", md);
  s.files.push_back("landscape.md");

  json j;
  j["problem"] = problem.name;
  j["problem_file"] = problem.file;
  j["checkpoint"] = problem.checkpoint.string();
  j["grid"] = canonical(axes);
  j["sense"] = to_string(sense);
  j["complete"] = s.complete;
  j["points"] = s.points.size();
  j["ensemble"] = problem.scene.ensemble;
  j["rank_correlation"] = num(s.rank_correlation);
  for (std::size_t k = 0; k < s.metric_names.size(); ++k) j["metric_rank_correlations"][s.metric_names[k]] = num(s.metric_rank_correlations[k]);
  j["model_best"] = s.model_best >= 0 ? json({{"point", s.model_best}, {"theta", to_std(s.points[static_cast<std::size_t>(s.model_best)].theta)},
                                               {"model_J", num(s.points[static_cast<std::size_t>(s.model_best)].model_J)},
                                               {"sph_J", num(s.sph_at_model_best)}, {"sph_rank", s.sph_rank_of_model_best},
                                               {"sph_rank_resolved", s.sph_resolved_rank_of_model_best}})
                                       : json(nullptr);
  j["sph_best"] = s.sph_best >= 0 ? json({{"point", s.sph_best}, {"theta", to_std(s.points[static_cast<std::size_t>(s.sph_best)].theta)},
                                           {"sph_J", num(s.points[static_cast<std::size_t>(s.sph_best)].sph_J)}})
                                   : json(nullptr);
  j["sph_values"] = s.sph_ranked;
  if (section)
    j["through"] = s.through_point >= 0 ? json({{"point", s.through_point},
                                                 {"model_J", num(s.points[static_cast<std::size_t>(s.through_point)].model_J)},
                                                 {"sph_J", num(s.points[static_cast<std::size_t>(s.through_point)].sph_J)},
                                                 {"sph_rank", s.sph_rank_of_through},
                                                 {"sph_rank_resolved", s.sph_resolved_rank_of_through}})
                                         : json(nullptr);
  if (s.gradient_sign_pairs > 0) {
    j["gradient_sign_agreement"] = num(s.gradient_sign_agreement);
    j["gradient_sign_pairs"] = s.gradient_sign_pairs;
    j["fd_step"] = options.fd_step;
  }
  write_file_atomic(options.dir / "summary.json", j.dump(2) + "\n");
  s.files.push_back("summary.json");
  return s;
}

}  // namespace surfsup::design
