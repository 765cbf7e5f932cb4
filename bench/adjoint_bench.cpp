// bench/adjoint_bench: cost of the adjoint rollout (issue 6) against the forward rollout on the
// benchmark scene of gnn_bench: a 13^3 lattice (2197 particles, spacing 0.025 m, R = 0.045 m)
// falling onto a sphere (radius 0.2 m at (0.5, 0.5, 0.15)) with the zero-penetration projection,
// a float network with random weights, for T steps; objective: mean squared distance to a target
// point over frames T/2 and T, gradient for the sphere's radius and height.
//   build-adjoint/bench/adjoint_bench [--cases 64x5:100,64x5:400,128x10:100] [--no-rollout] [--threads 2]
//                                     [--md results/bench/adjoint.md [--append]]
//
// Each case runs in a fresh forked process (so VmHWM, the peak resident set, is that case's own):
//   rollout  model::rollout, every frame kept (T + 1 frames returned): time and peak RSS;
//   adjoint  model::adjoint_rollout with every state stored (k = 1): the forward pass (stepping and
//            storing states), the reverse pass (recomputing each step's activations in training
//            mode, network backward with input gradients, feature and SDF VJPs), the peak RSS at the
//            end of the forward pass (read in AdjointOptions::after_forward) and at the end.
// --no-rollout skips the separate rollout process (the adjoint's forward pass is the same stepping).
// Acceleration normalisation: acc_mean = 0, acc_std = 1e-5 m per frame^2, initial velocity
// 1 mm per frame downwards: random weights cannot hold a column against gravity, so the block
// would fall through the container floor; this way it lands on the sphere and the graph keeps the
// size of a block in contact with a surface. Two OpenMP threads by default (the machine's two cores).
#include <omp.h>
#include <sys/wait.h>
#include <unistd.h>

#include <Eigen/Core>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "bench/markdown_reporter.h"
#include "core/atomic_path.h"
#include "core/error.h"
#include "model/adjoint_rollout.h"
#include "model/rollout.h"
#include "sdf/primitives.h"
#include "sdf/transform.h"

namespace {

using namespace surfsup;
using model::Positions;

constexpr int kSide = 13;
constexpr double kSpacing = 0.025;
constexpr double kRadius = 0.045;
int g_threads = 2;  // --threads

struct Case {
  int latent = 64, blocks = 5, steps = 100;
};

struct Scene {
  model::ModelConfig config;
  Positions x0, v0;
  sdf::SdfPtr sphere;
  explicit Scene(const Case& c) {
    config.features.radius = kRadius;
    config.features.vel_std = Eigen::Vector3d::Constant(1e-3);
    config.acc_mean = Eigen::Vector3d::Zero();
    config.acc_std = Eigen::Vector3d::Constant(1e-5);
    config.gnn = model::GnnConfig::small(model::FeatureBuilder(config.features).node_dim());
    config.gnn.latent = c.latent;
    config.gnn.message_passing = c.blocks;
    const double origin = 0.5 - 0.5 * kSpacing * (kSide - 1);
    x0.resize(kSide * kSide * kSide, 3);
    Eigen::Index i = 0;
    for (int x = 0; x < kSide; ++x)
      for (int y = 0; y < kSide; ++y)
        for (int z = 0; z < kSide; ++z, ++i) x0.row(i) << origin + x * kSpacing, origin + y * kSpacing, origin + z * kSpacing;
    v0 = Positions::Zero(x0.rows(), 3);
    v0.col(2).setConstant(-1e-3);
    sphere = std::make_shared<sdf::Transform>(std::make_shared<sdf::Sphere>(0.2), Eigen::Vector3d(0.5, 0.5, 0.15),
                                              Eigen::Vector3d::UnitZ(), 0.0, 1.0);
  }
};

model::TrajectoryObjective objective(int steps) {
  model::TrajectoryObjective o;
  o.frames = {steps / 2, steps};
  o.evaluate = [](std::span<const Positions> x, std::span<Positions> dJ_dx) {
    const Eigen::RowVector3d target(0.6, 0.5, 0.1);
    double J = 0;
    for (std::size_t f = 0; f < x.size(); ++f) {
      const double n = static_cast<double>(x[f].rows());
      for (Eigen::Index i = 0; i < x[f].rows(); ++i) {
        const Eigen::RowVector3d d = x[f].row(i) - target;
        J += d.squaredNorm() / n;
        dJ_dx[f].row(i) = 2 * d / n;
      }
    }
    return J;
  };
  return o;
}

double peak_rss_mb() {
  std::ifstream status("/proc/self/status");
  for (std::string line; std::getline(status, line);) {
    if (line.rfind("VmHWM:", 0) == 0) return std::stod(line.substr(6)) / 1024.0;  // kB
  }
  return 0;
}

std::string load_average() {
  std::ifstream f("/proc/loadavg");
  std::string a, b, c;
  f >> a >> b >> c;
  return fmt::format("{} {} {}", a, b, c);
}

// What a child process measures (every field a double, sent through a pipe).
struct Measured {
  double seconds = 0, backward_seconds = 0;
  double peak_mb = 0, peak_after_forward_mb = 0;
  double stored_mb = 0, workspace_mb = 0;
  double nodes = 0, edges = 0;
  double ok = 0, J = 0;
};

template <class Fn>
Measured in_child(Fn fn) {
  int fd[2];
  if (pipe(fd) != 0) fail("adjoint_bench: pipe failed");
  const pid_t pid = fork();
  if (pid == 0) {
    close(fd[0]);
    omp_set_num_threads(g_threads);
    Eigen::setNbThreads(g_threads);
    Measured m;
    try {
      m = fn();
    } catch (const std::exception& e) {
      fmt::print(stderr, "error: {}\n", e.what());
      _exit(1);
    }
    const bool sent = write(fd[1], &m, sizeof m) == static_cast<ssize_t>(sizeof m);
    _exit(sent ? 0 : 1);
  }
  close(fd[1]);
  Measured m;
  const bool got = pid > 0 && read(fd[0], &m, sizeof m) == static_cast<ssize_t>(sizeof m);
  close(fd[0]);
  if (pid > 0) waitpid(pid, nullptr, 0);
  if (!got) fail("adjoint_bench: a measuring process failed");
  return m;
}

model::RolloutOptions rollout_options() {
  model::RolloutOptions o;
  o.simulator.project = true;
  o.stop_on_leave = false;
  return o;
}

Measured run_rollout(const Case& c) {
  const Scene s(c);
  model::Model<float> net(s.config);
  net.init(1);
  const auto history = model::history_from_velocity(s.x0, s.v0, s.config.features.num_velocities);
  const auto start = std::chrono::steady_clock::now();
  const model::RolloutResult r = model::rollout(net, s.sphere.get(), history, c.steps, rollout_options());
  Measured m;
  m.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  m.peak_mb = peak_rss_mb();
  for (const model::StepStats& st : r.steps) {
    m.nodes += static_cast<double>(st.nodes) / r.steps_run();
    m.edges += static_cast<double>(st.edges) / r.steps_run();
  }
  m.ok = r.status.ok() ? 1 : 0;
  return m;
}

Measured run_adjoint(const Case& c) {
  const Scene s(c);
  model::Model<float> net(s.config);
  net.init(1);
  Measured m;
  model::AdjointOptions options;
  options.rollout = rollout_options();
  options.after_forward = [&m] { m.peak_after_forward_mb = peak_rss_mb(); };
  const std::vector<int> which = model::param_indices(*s.sphere, {"radius", "transform.translate_z"});
  const model::AdjointResult r = model::adjoint_rollout_from_velocity(net, s.sphere.get(), which, s.x0, s.v0, c.steps,
                                                                      objective(c.steps), options);
  m.peak_mb = peak_rss_mb();
  m.seconds = r.forward_seconds;
  m.backward_seconds = r.backward_seconds;
  m.stored_mb = static_cast<double>(r.stored_bytes) / (1 << 20);
  m.workspace_mb = static_cast<double>(r.workspace_bytes) / (1 << 20);
  m.ok = r.completed ? 1 : 0;
  m.J = r.J;
  return m;
}

std::vector<Case> parse_cases(const std::string& text) {
  std::vector<Case> cases;
  std::stringstream in(text);
  for (std::string item; std::getline(in, item, ',');) {
    Case c;
    if (std::sscanf(item.c_str(), "%dx%d:%d", &c.latent, &c.blocks, &c.steps) != 3 || c.latent < 1 || c.blocks < 1 ||
        c.steps < 1) {
      fail("adjoint_bench: case '{}' is not LxM:T (e.g. 64x5:100)", item);
    }
    cases.push_back(c);
  }
  return cases;
}

}  // namespace

int main(int argc, char** argv) try {
  std::string md, cases_text = "64x5:100,64x5:400,128x10:100";
  bool append = false, rollouts = true;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--md" && i + 1 < argc) {
      md = argv[++i];
    } else if (a == "--cases" && i + 1 < argc) {
      cases_text = argv[++i];
    } else if (a == "--append") {
      append = true;
    } else if (a == "--threads" && i + 1 < argc) {
      g_threads = std::atoi(argv[++i]);
    } else if (a == "--no-rollout") {
      rollouts = false;
    } else {
      fmt::print(stderr, "usage: adjoint_bench [--cases LxM:T,...] [--no-rollout] [--threads N] [--md FILE [--append]]\n");
      return 2;
    }
  }
  const std::vector<Case> cases = parse_cases(cases_text);
  const std::string load_before = load_average();
  std::string previous;  // --append: the file as it was
  if (!md.empty() && append) {
    std::ifstream f(md);
    std::stringstream old;
    old << f.rdbuf();
    previous = old.str() + "\n";
  }
  std::string table =
      "| L, M | T | nodes | edges (mean) | forward rollout (s) | ms / step | adjoint forward pass (s) | reverse pass (s) | "
      "reverse / forward | adjoint total / forward | peak RSS rollout (MB) | peak RSS adjoint after forward (MB) | "
      "peak RSS adjoint (MB) | stored states (MB) | simulator workspaces (MB) | reverse <= 3x forward |\n"
      "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n";
  // The results file is rewritten after every case, so an interrupted run keeps the cases it finished.
  const auto write_md = [&](const std::string& note) {
    if (md.empty()) return;
    std::string out = previous;
    if (!append) {
      out = fmt::format(
          "# Adjoint rollout cost on the benchmark scene\n\n"
          "Scene (gnn_bench's): a 13^3 lattice (2197 particles) of spacing 0.025 m centred in the unit-cube container, "
          "R = 0.045 m, falling at 1 mm per frame onto a sphere of radius 0.2 m at (0.5, 0.5, 0.15) with the "
          "zero-penetration projection; SURFSUP features; float network with random weights (acc_mean = 0, "
          "acc_std = 1e-5 m per frame^2: random weights cannot hold a column against gravity). Objective: mean squared "
          "distance to a point over frames T/2 and T; gradient for the sphere's radius and height, and the initial "
          "positions and velocities. {} OpenMP threads. One run per case, each in a fresh process (the rollout is "
          "itself T steps; the machine is shared, background jobs were paused, the load average is listed).\n\n"
          "Columns: forward rollout = `model::rollout` keeping every frame; adjoint forward pass = "
          "`adjoint_rollout`'s stepping that stores the states (k = 1: every frame); reverse pass = recomputing each "
          "step in training mode + network backward with input gradients (no weight gradients) + feature, SDF and "
          "projection VJPs; reverse / forward = reverse pass over the forward rollout (over the adjoint's forward pass "
          "where no separate rollout ran); adjoint total = forward pass + reverse pass. Peak RSS = VmHWM of the "
          "case's process (binary, scene, weights included); 'after forward' is read between the two passes. Stored "
          "states = the most bytes of kept frames (states, the objective's frames, the reverse pass's K + 2 adjoint "
          "frames and its segment) held at once; simulator workspaces = graph, features and the network's inference "
          "and training workspaces (one step's activations).\n\n",
          g_threads);
    }
    out += fmt::format("Command: `{}`\n\nMachine: {}\n\nLoad average (1, 5, 15 min) before: {}; {}\n\n{}",
                       bench::command_line(argc, argv), bench::machine_summary(), load_before, note, table);
    write_file_atomic(md, out);
  };
  for (const Case& c : cases) {
    fmt::print("case L = {}, M = {}, T = {}\n", c.latent, c.blocks, c.steps);
    std::fflush(stdout);
    Measured fwd;
    if (rollouts) {
      fwd = in_child([&] { return run_rollout(c); });
      fmt::print("  rollout: {:.2f} s, peak {:.0f} MB, {:.0f} edges\n", fwd.seconds, fwd.peak_mb, fwd.edges);
      std::fflush(stdout);
    }
    const Measured adj = in_child([&] { return run_adjoint(c); });
    fmt::print("  adjoint: forward {:.2f} s, reverse {:.2f} s, peak {:.0f} MB (after forward {:.0f} MB), stored {:.1f} MB, "
               "workspaces {:.0f} MB, J = {:.6g}{}\n",
               adj.seconds, adj.backward_seconds, adj.peak_mb, adj.peak_after_forward_mb, adj.stored_mb, adj.workspace_mb,
               adj.J, adj.ok ? "" : " (forward did not complete)");
    std::fflush(stdout);
    const double forward = rollouts ? fwd.seconds : adj.seconds;
    const std::string na = "-";
    table += fmt::format(
        "| {}, {} | {} | {} | {} | {} | {} | {:.2f} | {:.2f} | {:.2f} | {:.2f} | {} | {:.0f} | {:.0f} | {:.1f} | {:.0f} | {} |\n",
        c.latent, c.blocks, c.steps, rollouts ? fmt::format("{:.0f}", fwd.nodes) : na,
        rollouts ? fmt::format("{:.0f}", fwd.edges) : na, rollouts ? fmt::format("{:.2f}", fwd.seconds) : na,
        fmt::format("{:.1f}", 1e3 * forward / c.steps), adj.seconds, adj.backward_seconds, adj.backward_seconds / forward,
        (adj.seconds + adj.backward_seconds) / forward, rollouts ? fmt::format("{:.0f}", fwd.peak_mb) : na,
        adj.peak_after_forward_mb, adj.peak_mb, adj.stored_mb, adj.workspace_mb,
        adj.backward_seconds <= 3 * forward ? "yes" : "**no**");
    write_md("after: (run in progress)");
  }
  write_md("after: " + load_average());
  fmt::print("{}", table);
  if (!md.empty()) fmt::print("wrote {}\n", md);
  return 0;
} catch (const std::exception& e) {
  fmt::print(stderr, "error: {}\n", e.what());
  return 1;
}
