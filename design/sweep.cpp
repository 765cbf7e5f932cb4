#include "design/sweep.h"

#include <atomic>
#include <cmath>
#include <exception>
#include <mutex>
#include <numeric>
#include <random>
#include <thread>

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <omp.h>

#include "core/atomic_path.h"
#include "core/cluster.h"
#include "core/error.h"
#include "design/design_space.h"
#include "io/mesh_io.h"
#include "io/plot.h"
#include "io/png.h"
#include "sdf/marching_cubes.h"
#include "sdf/surface_toml.h"

namespace surfsup::design {
namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {

bool valid_start(const DesignSpace& space, const DesignSpec& spec, const Eigen::VectorXd& theta) {
  if (space.violation(theta) > 0) return false;
  try {
    space.apply(theta, *spec.make_surface());
  } catch (const Error&) {
    return false;
  }
  return true;
}

std::vector<double> to_std(const Eigen::VectorXd& v) { return {v.data(), v.data() + v.size()}; }
json num(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }
double from_num(const json& j) { return j.is_null() ? std::nan("") : j.get<double>(); }
Eigen::VectorXd from_std(const json& j) {
  const std::vector<double> v = j.get<std::vector<double>>();
  return Eigen::Map<const Eigen::VectorXd>(v.data(), static_cast<Eigen::Index>(v.size()));
}

// The fields of a start's RunSummary that the sweep's outputs use, for gathering them from the
// ranks that ran them (core/cluster.h). Doubles round-trip exactly (nlohmann writes 17 digits).
json run_to_json(const SweepStart& st) {
  const RunSummary& r = st.run;
  return {{"index", st.index}, {"problem", r.problem}, {"backend", r.backend}, {"status", static_cast<int>(r.status)},
          {"message", r.message}, {"evaluations", r.evaluations}, {"replayed", r.replayed},
          {"failed_evaluations", r.failed_evaluations}, {"theta_initial", to_std(r.theta_initial)},
          {"theta_final", to_std(r.theta_final)}, {"J_initial", num(r.J_initial)}, {"J_final", num(r.J_final)},
          {"best_index", r.best_index}, {"seconds", r.seconds}, {"dir", r.dir.string()}};
}

RunSummary run_from_json(const json& j) {
  RunSummary r;
  r.problem = j.at("problem").get<std::string>();
  r.backend = j.at("backend").get<std::string>();
  r.status = static_cast<OptimizeStatus>(j.at("status").get<int>());
  r.message = j.at("message").get<std::string>();
  r.evaluations = j.at("evaluations").get<int>();
  r.replayed = j.at("replayed").get<int>();
  r.failed_evaluations = j.at("failed_evaluations").get<int>();
  r.theta_initial = from_std(j.at("theta_initial"));
  r.theta_final = from_std(j.at("theta_final"));
  r.J_initial = from_num(j.at("J_initial"));
  r.J_final = from_num(j.at("J_final"));
  r.best_index = j.at("best_index").get<int>();
  r.seconds = j.at("seconds").get<double>();
  r.dir = j.at("dir").get<std::string>();
  return r;
}

}  // namespace

std::vector<Eigen::VectorXd> sweep_starts(const Problem& problem, std::vector<std::string>* notes) {
  if (!problem.sweep) fail("{}: the problem has no [sweep]", problem.file);
  const SweepSpec& sw = *problem.sweep;
  const DesignSpace space(problem.design);
  const int n = space.dim();
  const Eigen::VectorXd lo = space.theta_lower(), hi = space.theta_upper();
  std::vector<Eigen::VectorXd> out;
  if (sw.method == SweepMethod::kList) {
    for (std::size_t k = 0; k < sw.designs.size(); ++k) {
      if (!valid_start(space, problem.design, sw.designs[k]))
        fail("{}: sweep.designs[{}]: the design violates a linear constraint or is not a valid shape", problem.file, k);
      out.push_back(sw.designs[k]);
    }
    return out;
  }
  if (sw.method == SweepMethod::kGrid) {
    const int p = sw.points;
    std::vector<int> idx(static_cast<std::size_t>(n), 0);
    while (true) {
      Eigen::VectorXd t(n);
      for (int i = 0; i < n; ++i)
        t[i] = p == 1 ? 0.5 * (lo[i] + hi[i]) : lo[i] + (hi[i] - lo[i]) * idx[static_cast<std::size_t>(i)] / (p - 1.0);
      if (valid_start(space, problem.design, t)) out.push_back(t);
      else if (notes) notes->push_back(fmt::format("grid point ({}) dropped: infeasible", fmt::join(to_std(t), ", ")));
      int i = 0;
      while (i < n && ++idx[static_cast<std::size_t>(i)] == p) idx[static_cast<std::size_t>(i++)] = 0;
      if (i == n) break;
    }
    return out;
  }
  // Latin hypercube: per axis a permutation of the strata.
  std::mt19937_64 rng(static_cast<std::uint64_t>(problem.seed) * 7919u + 17u);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const int N = sw.starts;
  std::vector<std::vector<int>> perm(static_cast<std::size_t>(n));
  for (auto& p : perm) {
    p.resize(static_cast<std::size_t>(N));
    std::iota(p.begin(), p.end(), 0);
    std::shuffle(p.begin(), p.end(), rng);
  }
  for (int k = 0; k < N; ++k) {
    Eigen::VectorXd t(n);
    bool ok = false;
    for (int tries = 0; tries < 1000 && !ok; ++tries) {
      for (int i = 0; i < n; ++i) {
        // The first try uses the hypercube's stratum; later ones draw a fresh stratum.
        const int stratum = tries == 0 ? perm[static_cast<std::size_t>(i)][static_cast<std::size_t>(k)]
                                       : static_cast<int>(u(rng) * N) % N;
        t[i] = lo[i] + (hi[i] - lo[i]) * (stratum + u(rng)) / N;
      }
      ok = valid_start(space, problem.design, t);
    }
    if (!ok) fail("{}: sweep: no feasible start found in 1000 draws (check the bounds and linear constraints)", problem.file);
    out.push_back(t);
  }
  return out;
}

SweepSummary run_sweep(const Problem& problem, const model::Model<float>& model, const RunOptions& options) {
  SweepSummary s;
  s.dir = options.dir ? *options.dir : problem.output.dir;
  fs::create_directories(s.dir);
  const std::vector<Eigen::VectorXd> starts = sweep_starts(problem, &s.notes);
  s.starts.resize(starts.size());
  // Under MPI each rank runs the starts it owns (k mod ranks); one process owns them all.
  std::vector<int> mine;
  for (std::size_t k = 0; k < starts.size(); ++k)
    if (cluster::owns(k)) mine.push_back(static_cast<int>(k));
  const int workers = std::max(1, std::min<int>(problem.sweep->parallel, static_cast<int>(mine.size())));
  std::atomic<int> next{0};
  std::exception_ptr error;
  std::mutex error_mutex;
  const auto work = [&] {
    if (workers > 1) omp_set_num_threads(1);
    while (true) {
      const int m = next++;
      if (m >= static_cast<int>(mine.size())) return;
      const int k = mine[static_cast<std::size_t>(m)];
      try {
        RunOptions o = options;
        o.dir = s.dir / fmt::format("start_{}", k);
        o.start = starts[static_cast<std::size_t>(k)];
        o.full_outputs = false;
        o.log_prefix = fmt::format("start {}", k);
        o.resume = options.resume && fs::exists(*o.dir / "history.h5");
        s.starts[static_cast<std::size_t>(k)] = {k, starts[static_cast<std::size_t>(k)], run_design(problem, model, o)};
      } catch (...) {
        std::lock_guard<std::mutex> lock(error_mutex);
        if (!error) error = std::current_exception();
        next = static_cast<int>(mine.size());
      }
    }
  };
  {
    std::vector<std::thread> pool;
    for (int w = 0; w < workers; ++w) pool.emplace_back(work);
    for (auto& t : pool) t.join();
  }
  if (error) std::rethrow_exception(error);  // under MPI main() stops every rank
  if (cluster::size() > 1) {
    json part = json::array();
    for (int k : mine) part.push_back(run_to_json(s.starts[static_cast<std::size_t>(k)]));
    for (const std::string& text : cluster::allgather(part.dump()))
      for (const json& j : json::parse(text)) {
        const int k = j.at("index").get<int>();
        s.starts[static_cast<std::size_t>(k)] = {k, starts[static_cast<std::size_t>(k)], run_from_json(j)};
      }
  }

  const bool maximize = problem.objective.sense == Sense::kMaximize;
  for (const SweepStart& st : s.starts) {
    if (!std::isfinite(st.run.J_final)) continue;
    if (s.best_start < 0 || (maximize ? st.run.J_final > s.best_J : st.run.J_final < s.best_J)) {
      s.best_start = st.index;
      s.best_J = st.run.J_final;
    }
  }
  if (!cluster::is_root()) return s;  // rank 0 writes the sweep's own outputs
  const DesignSpace space(problem.design);
  const std::vector<std::string> names = space.names();

  // Table.
  std::string md = fmt::format("# Sweep: {}\n\n{} starts ({}), backend {}, {} at once{}.\n\n", problem.name,
                               s.starts.size(), to_string(problem.sweep->method),
                               s.starts.empty() ? "" : s.starts[0].run.backend, workers,
                               cluster::size() > 1 ? fmt::format(" on each of {} MPI ranks", cluster::size()) : "");
  // More than 8 free parameters (a DeepSDF code) make the table unreadable: they stay in sweep.csv.
  const bool wide = names.size() > 8;
  if (wide) md += fmt::format("The {} free parameters of each start are in `sweep.csv`.\n\n", names.size());
  std::string csv = "start";
  md += "| start |";
  for (const auto& n : names) {
    if (!wide) md += fmt::format(" {} initial |", n);
    csv += "," + n + "_initial";
  }
  for (const auto& n : names) {
    if (!wide) md += fmt::format(" {} final |", n);
    csv += "," + n + "_final";
  }
  md += " J initial | J final | evaluations | status |\n|---|";
  csv += ",J_initial,J_final,evaluations,status\n";
  for (std::size_t i = 0; i < (wide ? 0 : 2 * names.size()) + 4; ++i) md += "---|";
  md += "\n";
  json rows = json::array();
  const std::vector<std::string>& labels = problem.sweep->labels;
  for (const SweepStart& st : s.starts) {
    const auto k = static_cast<std::size_t>(st.index);
    const std::string label = k < labels.size() && !labels[k].empty() ? " " + labels[k] : "";
    md += fmt::format("| {}{}{} |", st.index, label, st.index == s.best_start ? " (best)" : "");
    csv += fmt::format("{}", st.index);
    for (Eigen::Index i = 0; i < st.theta0.size(); ++i) {
      if (!wide) md += fmt::format(" {:.4g} |", st.theta0[i]);
      csv += fmt::format(",{:.17g}", st.theta0[i]);
    }
    for (Eigen::Index i = 0; i < st.run.theta_final.size(); ++i) {
      if (!wide) md += fmt::format(" {:.4g} |", st.run.theta_final[i]);
      csv += fmt::format(",{:.17g}", st.run.theta_final[i]);
    }
    md += fmt::format(" {:.6g} | {:.6g} | {} | {} |\n", st.run.J_initial, st.run.J_final, st.run.evaluations,
                      to_string(st.run.status));
    csv += fmt::format(",{:.17g},{:.17g},{},{}\n", st.run.J_initial, st.run.J_final, st.run.evaluations,
                       to_string(st.run.status));
    rows.push_back({{"start", st.index}, {"theta_initial", to_std(st.theta0)}, {"theta_final", to_std(st.run.theta_final)},
                    {"J_initial", num(st.run.J_initial)}, {"J_final", num(st.run.J_final)},
                    {"evaluations", st.run.evaluations}, {"status", to_string(st.run.status)},
                    {"message", st.run.message}});
  }
  for (const auto& n : s.notes) md += "\n- " + n;

  // Plots.
  io::PlotSeries fin{"final J", {}, {}, {214, 39, 40}, false, true}, ini{"initial J", {}, {}, {31, 119, 180}, false, true};
  std::vector<io::PlotSeries> params;
  const io::Rgb colors[] = {{31, 119, 180}, {255, 127, 14}, {44, 160, 44}, {148, 103, 189}, {140, 86, 75}};
  const Eigen::VectorXd lo = space.theta_lower(), hi = space.theta_upper();
  for (int i = 0; i < space.dim(); ++i)
    params.push_back({names[static_cast<std::size_t>(i)] + " final (fraction of bounds)", {}, {}, colors[i % 5], false, true});
  for (const SweepStart& st : s.starts) {
    fin.x.push_back(st.index);
    fin.y.push_back(st.run.J_final);
    ini.x.push_back(st.index);
    ini.y.push_back(st.run.J_initial);
    for (int i = 0; i < space.dim(); ++i) {
      params[static_cast<std::size_t>(i)].x.push_back(st.index);
      params[static_cast<std::size_t>(i)].y.push_back(hi[i] > lo[i] ? (st.run.theta_final[i] - lo[i]) / (hi[i] - lo[i]) : 0.5);
    }
  }
  io::PlotOptions po;
  po.title = "robustness: objective per start";
  po.x_label = "start";
  po.y_label = "J (learned model)";
  try {
    io::write_png(s.dir / "robustness.png", io::line_plot({ini, fin}, po));
    po.title = "final parameters per start";
    po.y_label = "(theta - lower) / (upper - lower)";
    io::write_png(s.dir / "parameters.png", io::line_plot(params, po));
    md += "\n\n![robustness](robustness.png)\n\n![parameters](parameters.png)\n";
  } catch (const Error& e) {
    md += fmt::format("\n\nNo plots: {}\n", e.what());
  }

  json j;
  j["problem"] = problem.name;
  j["method"] = to_string(problem.sweep->method);
  j["starts"] = rows;
  j["best_start"] = s.best_start;
  j["best_J"] = num(s.best_J);
  if (s.best_start >= 0) {
    const SweepStart& b = s.starts[static_cast<std::size_t>(s.best_start)];
    sdf::SdfPtr fin_surface = problem.design.make_surface();
    space.apply(b.run.theta_final, *fin_surface);
    write_file_atomic(s.dir / "final_design.toml", sdf::surface_to_toml(*fin_surface));
    io::write_mesh(s.dir / "final_design.stl", design_mesh(*fin_surface, problem, problem.output.mesh_resolution));
    if (problem.output.verify_sph) {
      const SphEvaluation a = sph_objective(problem, b.theta0), c = sph_objective(problem, b.run.theta_final);
      s.sph = {true, a.J, c.J, a.J_stderr, c.J_stderr, {}, a.status, c.status, 0.0};
      j["sph_verification_best_start"] = {{"J_initial", num(a.J)}, {"J_final", num(c.J)},
                                          {"J_initial_stderr", num(a.J_stderr)}, {"J_final_stderr", num(c.J_stderr)},
                                          {"status_initial", a.status}, {"status_final", c.status}};
      md += fmt::format("\nBest start {} under the SPH ground truth: J initial {}, final {}.\n", s.best_start,
                        with_stderr(a.J, a.J_stderr), with_stderr(c.J, c.J_stderr));
      // The [[output.metrics]] of the same SPH runs, judged where the metric states its sense.
      if (!problem.output.metrics.empty())
        md += "\n| metric | better | initial (SPH) | final (SPH) | final better under SPH |\n|---|---|---|---|---|\n";
      for (std::size_t k = 0; k < problem.output.metrics.size(); ++k) {
        const std::string& name = problem.output.metrics[k].first;
        const double m0 = a.metrics[k], m1 = c.metrics[k];  // sph_objective gives every metric (NaN if failed)
        const std::optional<Sense>& sense = problem.output.metric_sense[k];
        s.sph.metrics.push_back({name, {m0, m1}});
        j["sph_verification_best_start"]["metrics"][name] = {{"initial", num(m0)}, {"final", num(m1)}};
        md += fmt::format("| {} | {} | {:.4g} | {:.4g} | {} |\n", name, better_direction(sense), m0, m1,
                          metric_verdict(sense, m0, m1));
      }
    }
  }
  write_file_atomic(s.dir / "sweep.md", md);
  write_file_atomic(s.dir / "sweep.csv", csv);
  write_file_atomic(s.dir / "summary.json", j.dump(2) + "\n");
  return s;
}

}  // namespace surfsup::design
