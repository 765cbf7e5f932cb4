// bench/gnn_bench: the learned simulator's cost on the benchmark scene (issue 3): radius graph,
// features, network forward (a rollout step) and forward + full backward (a training step), for
// the shipped (L = 64, M = 5) and the paper's (L = 128, M = 10) network on 1 and 2 threads, beside
// Eigen SGEMM on the forward's own matrix shapes measured in the same run.
//   build/bench/gnn_bench [--md results/bench/gnn.md] [google-benchmark flags]
//
// Scene: a 13^3 lattice (2197 particles) of spacing 0.025 m centred in the unit-cube container,
// R = 0.045 m (50,653 edges with self-edges), 6 frames of history falling 1 mm per frame, SURFSUP
// features (25 per node, walls on) with F and grad F of a sphere below the block. Float network.
//
// Times are the fastest of 5 repetitions (the machine is shared). Memory: "workspace" is the bytes
// GnnWorkspace holds (exact); "peak RSS" is VmHWM from /proc/self/status of a child forked before
// any benchmark that builds the scene and one network and runs two steps (binary included).
#include <benchmark/benchmark.h>
#include <omp.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <fstream>
#include <map>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "bench/markdown_reporter.h"
#include "core/atomic_path.h"
#include "model/features.h"
#include "model/gnn.h"
#include "model/radius_graph.h"
#include "sdf/primitives.h"

namespace {

using namespace surfsup;
using model::Positions;
using Matf = ad::Mat<float>;

constexpr int kSide = 13;
constexpr double kSpacing = 0.025;
constexpr double kRadius = 0.045;
constexpr int kFrames = 6;
// GnnConfig::small() and GnnConfig::paper().
constexpr std::array<std::array<int, 2>, 2> kConfigs = {{{64, 5}, {128, 10}}};
// PyTorch 1.13 CPU, the same network and scene on this 2-core machine (issue 3), seconds.
constexpr std::array<double, 2> kTorchStep = {0.47, 2.8};
constexpr std::array<double, 2> kTorchTrain = {2.1, 11.7};

struct Scene {
  std::vector<Positions> history;
  Eigen::VectorXd F;
  Positions grad_F;
  model::FeatureBuilder features{feature_config()};
  model::Graph graph;
  Matf node, edge;

  static model::FeatureConfig feature_config() {
    model::FeatureConfig c;
    c.radius = kRadius;
    c.vel_std = Eigen::Vector3d::Constant(1e-3);
    return c;
  }
  Scene() {
    const double origin = 0.5 - 0.5 * kSpacing * (kSide - 1);
    Positions base(kSide * kSide * kSide, 3);
    Eigen::Index i = 0;
    for (int x = 0; x < kSide; ++x)
      for (int y = 0; y < kSide; ++y)
        for (int z = 0; z < kSide; ++z, ++i) base.row(i) << origin + x * kSpacing, origin + y * kSpacing, origin + z * kSpacing;
    for (int k = 0; k < kFrames; ++k) {
      history.push_back(base);
      history.back().col(2).array() -= 1e-3 * (kFrames - 1 - k);
    }
    Positions local = history.back();
    local.rowwise() -= Eigen::RowVector3d(0.5, 0.5, 0.15);
    sdf::Sphere(0.2).values_and_gradients(local, F, grad_F);
    graph = model::radius_graph(history.back(), kRadius);
    node.resize(base.rows(), features.node_dim());
    edge.resize(graph.num_edges(), model::kEdgeFeatureDim);
    features.forward<float>(inputs(), graph, node, edge);
  }
  model::FeatureInputs inputs() const { return {history, &F, &grad_F, {}}; }
  Eigen::Index n() const { return node.rows(); }
  Eigen::Index e() const { return edge.rows(); }
};

const Scene& scene() {
  static const Scene s;
  return s;
}

struct Network {
  ad::ParamBuffer<float> params;
  model::Gnn<float> gnn;
  explicit Network(std::size_t c)
      : gnn(params, c == 0 ? model::GnnConfig::small(scene().features.node_dim())
                           : model::GnnConfig::paper(scene().features.node_dim())) {
    std::mt19937_64 rng(1);
    gnn.init(params, rng);
  }
};

const Network& network(std::size_t c) {
  static std::map<std::size_t, std::unique_ptr<Network>> cache;
  if (!cache.count(c)) cache[c] = std::make_unique<Network>(c);
  return *cache[c];
}

// The forward's GEMMs, y (rows x cols) += x (rows x inner) * W (inner x cols), in its order.
struct Gemm {
  Eigen::Index rows, inner, cols;
};
std::vector<Gemm> forward_gemms(const model::GnnConfig& c, Eigen::Index n, Eigen::Index e) {
  const Eigen::Index L = c.latent;
  std::vector<Gemm> g = {{n, c.node_in, L}, {n, L, L}, {n, L, L}, {e, c.edge_in, L}, {e, L, L}, {e, L, L}};
  for (int m = 0; m < c.message_passing; ++m) {
    for (const Gemm& x : {Gemm{n, L, L}, Gemm{n, L, L}, Gemm{e, L, L}, Gemm{e, L, L}, Gemm{e, L, L},
                          Gemm{n, 2 * L, L}, Gemm{n, L, L}, Gemm{n, L, L}}) {
      g.push_back(x);
    }
  }
  for (const Gemm& x : {Gemm{n, L, L}, Gemm{n, L, L}, Gemm{n, L, c.out_dim}}) g.push_back(x);
  return g;
}
double flops(const std::vector<Gemm>& gemms) {
  double f = 0;
  for (const Gemm& g : gemms) f += 2.0 * static_cast<double>(g.rows * g.inner * g.cols);
  return f;
}

void set_threads(int t) {
  omp_set_num_threads(t);
  Eigen::setNbThreads(t);
}

long minor_faults() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_minflt;
}
double peak_rss_mb() {
  std::ifstream status("/proc/self/status");
  for (std::string line; std::getline(status, line);) {
    if (line.rfind("VmHWM:", 0) == 0) return std::stod(line.substr(6)) / 1024.0;  // kB
  }
  return 0;
}

void bm_graph(benchmark::State& state, int threads) {
  set_threads(threads);
  model::RadiusGraphBuilder builder;
  model::Graph g;
  builder.build(scene().history.back(), kRadius, g);  // warm: buffers allocated and touched
  for (auto _ : state) {
    builder.build(scene().history.back(), kRadius, g);
    benchmark::DoNotOptimize(g.senders.data());
  }
  state.counters["edges"] = static_cast<double>(g.num_edges());
}

void bm_features(benchmark::State& state, int threads) {
  set_threads(threads);
  const Scene& s = scene();
  Matf node(s.n(), s.features.node_dim()), edge(s.e(), model::kEdgeFeatureDim);
  s.features.forward<float>(s.inputs(), s.graph, node, edge);
  for (auto _ : state) {
    s.features.forward<float>(s.inputs(), s.graph, node, edge);
    benchmark::DoNotOptimize(node.data());
  }
}

// mode kInference: a rollout step; kTraining: the forward half of a training step.
void bm_forward(benchmark::State& state, std::size_t c, int threads, model::ForwardMode mode) {
  set_threads(threads);
  const Scene& s = scene();
  const Network& net = network(c);
  model::GnnWorkspace<float> ws;
  Matf out(s.n(), 3);
  net.gnn.forward(net.params, s.node, s.edge, s.graph, ws, out, mode);  // the steady state
  const long faults = minor_faults();
  for (auto _ : state) {
    net.gnn.forward(net.params, s.node, s.edge, s.graph, ws, out, mode);
    benchmark::DoNotOptimize(out.data());
  }
  state.counters["faults"] = benchmark::Counter(static_cast<double>(minor_faults() - faults), benchmark::Counter::kAvgIterations);
  state.counters["workspace_MB"] = static_cast<double>(ws.bytes()) / (1 << 20);
}

void bm_train(benchmark::State& state, std::size_t c, int threads) {
  set_threads(threads);
  const Scene& s = scene();
  const Network& net = network(c);
  model::GnnWorkspace<float> ws;
  ad::ParamBuffer<float> grad = net.params.zeros_like();
  Matf out(s.n(), 3);
  const Matf dL_dout = Matf::Constant(s.n(), 3, 1e-3f);
  Matf dL_dnode(s.n(), s.features.node_dim()), dL_dedge(s.e(), model::kEdgeFeatureDim);
  const auto step = [&] {
    grad.values().setZero();
    dL_dnode.setZero();
    dL_dedge.setZero();
    net.gnn.forward(net.params, s.node, s.edge, s.graph, ws, out, model::ForwardMode::kTraining);
    net.gnn.backward(net.params, s.node, s.edge, ws, dL_dout, &grad, dL_dnode, dL_dedge);
  };
  step();  // a training loop's steady state
  const long faults = minor_faults();
  for (auto _ : state) {
    step();
    benchmark::DoNotOptimize(grad.values().data());
  }
  state.counters["faults"] = benchmark::Counter(static_cast<double>(minor_faults() - faults), benchmark::Counter::kAvgIterations);
  state.counters["workspace_MB"] = static_cast<double>(ws.bytes()) / (1 << 20);
}

// The forward's GEMMs alone: same shapes, same order, y += x W as linear_forward runs them. With
// `training`, each is followed by its two backward products as linear_vjp runs them,
// dL_dx += dL_dy W^T and dL_dW += x^T dL_dy: the GEMM floor of a training step.
void bm_gemm(benchmark::State& state, std::size_t c, int threads, bool training) {
  set_threads(threads);
  const std::vector<Gemm> gemms = forward_gemms(network(c).gnn.config(), scene().n(), scene().e());
  std::vector<Matf> x, w, y, dx, dw;
  for (const Gemm& g : gemms) {
    x.push_back(Matf::Random(g.rows, g.inner));
    w.push_back(Matf::Random(g.inner, g.cols));
    y.push_back(Matf::Zero(g.rows, g.cols));
    if (training) {
      dx.push_back(Matf::Zero(g.rows, g.inner));
      dw.push_back(Matf::Zero(g.inner, g.cols));
    }
  }
  const auto run = [&] {
    for (std::size_t k = 0; k < gemms.size(); ++k) {
      y[k].noalias() += x[k] * w[k];
      if (training) {
        dx[k].noalias() += y[k] * w[k].transpose();
        dw[k].noalias() += x[k].transpose() * y[k];
      }
    }
  };
  run();
  for (auto _ : state) {
    run();
    benchmark::DoNotOptimize(y.back().data());
  }
  state.counters["GFLOP"] = (training ? 3 : 1) * flops(gemms) / 1e9;
}

// Peak RSS (MB) of a fresh process that builds the scene and network c and runs two rollout steps
// (training: two training steps) on one thread: measured in a forked child, before the parent has
// touched OpenMP or allocated anything of its own.
double fresh_peak_rss_mb(std::size_t c, bool training) {
  int fd[2];
  if (pipe(fd) != 0) return 0;
  const pid_t pid = fork();
  if (pid == 0) {
    close(fd[0]);
    set_threads(1);
    const Scene& s = scene();
    const Network& net = network(c);
    model::GnnWorkspace<float> ws;
    ad::ParamBuffer<float> grad = net.params.zeros_like();
    Matf out(s.n(), 3);
    const Matf dL_dout = Matf::Constant(s.n(), 3, 1e-3f);
    Matf dL_dnode(s.n(), s.features.node_dim()), dL_dedge(s.e(), model::kEdgeFeatureDim);
    for (int k = 0; k < 2; ++k) {
      net.gnn.forward(net.params, s.node, s.edge, s.graph, ws, out,
                      training ? model::ForwardMode::kTraining : model::ForwardMode::kInference);
      if (training) net.gnn.backward(net.params, s.node, s.edge, ws, dL_dout, &grad, dL_dnode, dL_dedge);
    }
    const double mb = peak_rss_mb();
    const bool ok = write(fd[1], &mb, sizeof mb) == static_cast<ssize_t>(sizeof mb);
    _exit(ok ? 0 : 1);
  }
  close(fd[1]);
  double mb = 0;
  if (pid < 0 || read(fd[0], &mb, sizeof mb) != static_cast<ssize_t>(sizeof mb)) mb = 0;
  close(fd[0]);
  if (pid > 0) waitpid(pid, nullptr, 0);
  return mb;
}

std::string load_average() {
  std::ifstream f("/proc/loadavg");
  std::string a, b, c;
  f >> a >> b >> c;
  return fmt::format("{} {} {}", a, b, c);
}

std::string config_name(std::size_t c) { return fmt::format("L{}_M{}", kConfigs[c][0], kConfigs[c][1]); }

}  // namespace

int main(int argc, char** argv) {
  std::vector<char*> args;
  const std::string md = surfsup::bench::take_md_option(argc, argv, args);
  const std::string load_before = load_average();
  // Before anything else: the children must not inherit OpenMP threads or the parent's heap.
  std::map<std::pair<std::size_t, bool>, double> peak_rss;
  if (!md.empty()) {
    for (std::size_t c = 0; c < kConfigs.size(); ++c) {
      for (const bool training : {false, true}) peak_rss[{c, training}] = fresh_peak_rss_mb(c, training);
    }
  }
  const auto reg = [](const std::string& name, auto fn, auto... a) {
    benchmark::RegisterBenchmark(name.c_str(), fn, a...)
        ->Unit(benchmark::kMillisecond)
        ->UseRealTime()
        ->Repetitions(5)
        ->ComputeStatistics("min", [](const std::vector<double>& v) { return *std::min_element(v.begin(), v.end()); })
        ->ReportAggregatesOnly(true);
  };
  for (const int t : {1, 2}) {
    reg(fmt::format("graph/threads:{}", t), bm_graph, t);
    reg(fmt::format("features/threads:{}", t), bm_features, t);
    for (std::size_t c = 0; c < kConfigs.size(); ++c) {
      reg(fmt::format("gemm/{}/threads:{}", config_name(c), t), bm_gemm, c, t, false);
      reg(fmt::format("gemm_train/{}/threads:{}", config_name(c), t), bm_gemm, c, t, true);
      reg(fmt::format("forward/{}/threads:{}", config_name(c), t), bm_forward, c, t, model::ForwardMode::kInference);
      reg(fmt::format("forward_training/{}/threads:{}", config_name(c), t), bm_forward, c, t,
          model::ForwardMode::kTraining);
      reg(fmt::format("train/{}/threads:{}", config_name(c), t), bm_train, c, t);
    }
  }
  int n = static_cast<int>(args.size());
  benchmark::Initialize(&n, args.data());
  surfsup::bench::CollectingReporter rep;
  benchmark::RunSpecifiedBenchmarks(&rep);
  const std::string load_after = load_average();

  if (!md.empty()) {
    // Fastest of the repetitions (ms; the machine is shared) and counters, by benchmark name.
    std::map<std::string, double> ms;
    std::map<std::string, std::map<std::string, double>> counters;
    for (const auto& r : rep.runs()) {
      if (r.aggregate_name != "min") continue;
      const std::string name = r.run_name.function_name;
      ms[name] = r.GetAdjustedRealTime();
      for (const auto& [k, v] : r.counters) counters[name][k] = v.value;
    }
    const auto get = [&](const std::string& what, std::size_t c, int t) {
      const auto it = ms.find(fmt::format("{}/{}/threads:{}", what, config_name(c), t));
      return it == ms.end() ? 0.0 : it->second;
    };
    const auto get_counter = [&](const std::string& what, std::size_t c, int t, const std::string& k) {
      return counters[fmt::format("{}/{}/threads:{}", what, config_name(c), t)][k];
    };
    const auto plain = [&](const std::string& what, int t) { return ms[fmt::format("{}/threads:{}", what, t)]; };
    const Scene& s = scene();
    std::string out = fmt::format(
        "# GNN cost on the benchmark scene\n\n"
        "Scene: {}^3 lattice ({} particles) of spacing {} m in the unit cube, R = {} m, {} edges with "
        "self-edges, {} frames of history, SURFSUP features ({} per node). Float network, Eigen GEMMs; the fastest "
        "of 5 repetitions (the machine is shared with other work; the load average is below).\n\n"
        "Command: `{}`\n\nMachine: {}\n\nLoad average (1, 5, 15 min) before: {}; after: {}\n\n",
        kSide, s.n(), kSpacing, kRadius, s.e(), kFrames, s.features.node_dim(),
        surfsup::bench::command_line(argc, argv), surfsup::bench::machine_summary(), load_before, load_after);
    out += "| threads | graph build (ms) | features (ms) |\n|---:|---:|---:|\n";
    for (const int t : {1, 2}) out += fmt::format("| {} | {:.3f} | {:.3f} |\n", t, plain("graph", t), plain("features", t));
    const auto mark = [](bool ok) { return ok ? "yes" : "**no**"; };
    std::string fwd_table =
        "\n### Forward (rollout step)\n\n"
        "| L, M | threads | forward (ms) | its GEMMs alone (ms) | forward / GEMMs | GEMM GFLOP | SGEMM GFLOP/s | "
        "forward GFLOP/s (% of SGEMM) | workspace (MB) | peak RSS (MB) | graph + features + forward (ms) | "
        "vs PyTorch |\n|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n";
    std::string train_table =
        "\n### Training step (forward + full backward)\n\n"
        "| L, M | threads | training step (ms) | training / forward | of which forward in training mode (ms) | "
        "its GEMMs alone (ms) | training GEMMs / forward GEMMs | workspace (MB) | peak RSS (MB) | vs PyTorch |\n"
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n";
    std::string targets =
        "\n### Targets\n\n| L, M | threads | forward GEMM share >= 50 % of SGEMM | forward <= 1.5x its GEMMs | "
        "training <= 3x forward | step >= 5x PyTorch | training >= 5x PyTorch |\n|---|---:|---:|---:|---:|---:|---:|\n";
    for (std::size_t c = 0; c < kConfigs.size(); ++c) {
      for (const int t : {1, 2}) {
        const double fwd = get("forward", c, t), gemm = get("gemm", c, t), train = get("train", c, t);
        const double gemm_train = get("gemm_train", c, t);
        const double gflop = get_counter("gemm", c, t, "GFLOP");
        const double step = plain("graph", t) + plain("features", t) + fwd;
        const double step_speedup = kTorchStep[c] * 1e3 / step, train_speedup = kTorchTrain[c] * 1e3 / train;
        const std::string lm = fmt::format("{}, {}", kConfigs[c][0], kConfigs[c][1]);
        fwd_table += fmt::format(
            "| {} | {} | {:.1f} | {:.1f} | {:.2f} | {:.2f} | {:.0f} | {:.0f} ({:.0f} %) | {:.0f} | {:.0f} | {:.1f} | "
            "{:.1f}x |\n",
            lm, t, fwd, gemm, fwd / gemm, gflop, gflop / gemm * 1e3, gflop / fwd * 1e3, 100 * gemm / fwd,
            get_counter("forward", c, t, "workspace_MB"), peak_rss[{c, false}], step,
            step_speedup);
        train_table += fmt::format("| {} | {} | {:.1f} | {:.2f} | {:.1f} | {:.1f} | {:.2f} | {:.0f} | {:.0f} | {:.1f}x |\n",
                                   lm, t, train, train / fwd, get("forward_training", c, t), gemm_train,
                                   gemm_train / gemm,
                                   get_counter("train", c, t, "workspace_MB"),
                                   peak_rss[{c, true}], train_speedup);
        targets += fmt::format("| {} | {} | {} | {} | {} | {} | {} |\n", lm, t, mark(gemm / fwd >= 0.5),
                               mark(fwd <= 1.5 * gemm), mark(train <= 3 * fwd), mark(step_speedup >= 5),
                               mark(train_speedup >= 5));
      }
    }
    out += fwd_table + train_table + targets;
    out +=
        "\nforward: `Gnn::forward` in inference mode on given features. Its GEMMs alone: the forward's matrix "
        "shapes in its order as `y += x W` on random data; SGEMM GFLOP/s is their throughput, and forward "
        "GFLOP/s the same FLOPs over the whole forward's time. Training step: zeroing the gradients, forward in "
        "training mode (keeping every block's activations; also timed alone), backward to the parameters and to "
        "the node and edge features; its GEMMs alone add each "
        "layer's `dL_dx += dL_dy W^T` and `dL_dW += x^T dL_dy`, so training GEMMs / forward GEMMs is the GEMM "
        "floor of training / forward (3 if the backward's products ran as fast as the forward's; Eigen runs the "
        "weight-gradient products, which sum over the E rows, slower). Workspace: the bytes `GnnWorkspace` holds; "
        "peak RSS: VmHWM of a fresh process (forked before the benchmarks) "
        "that builds the scene and the network and runs two steps on one thread, so it includes the binary, "
        "the scene, the parameters (and for training their gradient and the feature adjoints). vs PyTorch: PyTorch 1.13's 0.47 s and 2.8 s per "
        "rollout step over graph + features + forward, and its 2.1 s and 11.7 s per training step over ours.\n";
    surfsup::write_file_atomic(md, out);
    fmt::print("wrote {}\n", md);
  }
  benchmark::Shutdown();
  return 0;
}
