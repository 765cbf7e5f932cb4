// bench/neural_sdf_bench: F + grad F of a SIREN neural SDF (sdf/neural_sdf.h, width 64, depth 3)
// on 65536 points, double and float kernels, 1 and 2 threads, against Eigen's GEMM throughput on
// the kernel's own matrix shapes measured in the same run (per block of 256 points and per hidden
// layer: the activations and the three tangents times W^T).
//   build/bench/neural_sdf_bench [--md results/bench/neural_sdf.md] [google-benchmark flags]
#include <benchmark/benchmark.h>
#include <omp.h>

#include <map>
#include <random>

#include <fmt/format.h>

#include "bench/markdown_reporter.h"
#include "core/atomic_path.h"
#include "sdf/neural_sdf.h"

namespace {
using namespace surfsup::sdf;

constexpr int kPoints = 1 << 16, kBlock = 256, kWidth = 64, kDepth = 3;

const NeuralSdf& net() {
  static const NeuralSdf n = [] {
    SirenNetwork s = SirenNetwork::random(kWidth, kDepth, 1);
    s.scale = 0.5;
    return NeuralSdf(std::move(s));
  }();
  return n;
}

const Points& points() {
  static const Points p = [] {
    std::mt19937_64 rng(2);
    std::uniform_real_distribution<double> u(-0.45, 0.45);  // inside the box: the GEMM path only
    Points q(kPoints, 3);
    for (int i = 0; i < kPoints; ++i)
      for (int k = 0; k < 3; ++k) q(i, k) = u(rng);
    return q;
  }();
  return p;
}

// GEMM flops of one F + grad F evaluation of every point: per layer 4 products (h and 3 tangents)
// of (points x fan_in) by (fan_in x width), and the output layer's 4 matrix-vector products.
double gemm_flops() {
  double f = 0;
  for (int l = 0; l < kDepth; ++l) f += 4.0 * 2.0 * kPoints * (l == 0 ? 3 : kWidth) * kWidth;
  return f + 4.0 * 2.0 * kPoints * kWidth;
}

void bm_network(benchmark::State& state, bool use_float, int threads) {
  NeuralSdf n = net();
  n.set_float_kernels(use_float);
  Eigen::VectorXd F;
  Points G;
  omp_set_num_threads(threads);
  for (auto _ : state) {
    n.values_and_gradients(points(), F, G);
    benchmark::DoNotOptimize(F.data());
  }
  state.SetItemsProcessed(state.iterations() * kPoints);
}

// The same GEMMs alone, in blocks of kBlock points, parallel over blocks as the kernel is.
template <class S>
void bm_gemms(benchmark::State& state, int threads) {
  using Mat = Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic>;
  std::vector<Mat> W;
  for (int l = 0; l <= kDepth; ++l) W.push_back(Mat::Random(l == kDepth ? 1 : kWidth, l == 0 ? 3 : kWidth));
  omp_set_num_threads(threads);
  const int blocks = kPoints / kBlock;
  for (auto _ : state) {
#pragma omp parallel for schedule(dynamic, 1)
    for (int b = 0; b < blocks; ++b) {
      // Inputs of the block's size (Mat::Random would take rand()'s lock in every thread).
      Mat h = Mat::Constant(kBlock, 3, S(0.1) * static_cast<S>(b % 7)), out;
      std::array<Mat, 3> t;
      for (auto& m : t) m = Mat::Constant(kBlock, 3, S(0.2));
      for (int l = 0; l < kDepth; ++l) {
        out.noalias() = h * W[static_cast<std::size_t>(l)].transpose();
        for (auto& m : t) {
          Mat o = m * W[static_cast<std::size_t>(l)].transpose();
          m.swap(o);
        }
        h.swap(out);
      }
      Mat f = h * W.back().transpose();
      for (auto& m : t) f += m * W.back().transpose();
      benchmark::DoNotOptimize(f.data());
    }
  }
  state.SetItemsProcessed(state.iterations() * kPoints);
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<char*> args;
  const std::string md = surfsup::bench::take_md_option(argc, argv, args);
  for (int t : {1, 2}) {
    benchmark::RegisterBenchmark(fmt::format("network/double/threads:{}", t).c_str(), bm_network, false, t)->UseRealTime()->Unit(benchmark::kMillisecond);
    benchmark::RegisterBenchmark(fmt::format("network/float/threads:{}", t).c_str(), bm_network, true, t)->UseRealTime()->Unit(benchmark::kMillisecond);
    benchmark::RegisterBenchmark(fmt::format("gemms/double/threads:{}", t).c_str(), bm_gemms<double>, t)->UseRealTime()->Unit(benchmark::kMillisecond);
    benchmark::RegisterBenchmark(fmt::format("gemms/float/threads:{}", t).c_str(), bm_gemms<float>, t)->UseRealTime()->Unit(benchmark::kMillisecond);
  }
  int n = static_cast<int>(args.size());
  benchmark::Initialize(&n, args.data());
  surfsup::bench::CollectingReporter rep;
  benchmark::RunSpecifiedBenchmarks(&rep);
  if (!md.empty()) {
    std::map<std::string, double> seconds;  // per evaluation of all points
    for (const auto& r : rep.runs()) {
      std::string name = r.benchmark_name();
      name = name.substr(0, name.rfind("/real_time"));
      seconds[name] = r.real_accumulated_time / static_cast<double>(r.iterations);
    }
    const double flops = gemm_flops();
    std::string out = fmt::format(
        "# Neural SDF throughput: F + grad F of a SIREN\n\n`NeuralSdf::values_and_gradients` on {} points inside the box "
        "of a {} x {} SIREN (blocks of {} points through the layers as GEMMs, with the three tangents of grad F), "
        "against Eigen's GEMM on the same shapes alone (`gemms`: per block and layer the activations and the three "
        "tangents times W^T, and the output layer) in the same run. GEMM GFLOP per evaluation: {:.3f}.\n\n"
        "Command: `{}`\n\nMachine: {}\n\n"
        "| kernels | threads | network (ms) | Mpts/s | its GEMMs alone (ms) | GEMM GFLOP/s alone | network GEMM GFLOP/s | share of GEMM throughput |\n"
        "|---|---:|---:|---:|---:|---:|---:|---:|\n",
        kPoints, kDepth, kWidth, kBlock, flops / 1e9, surfsup::bench::command_line(argc, argv), surfsup::bench::machine_summary());
    for (const char* k : {"double", "float"})
      for (int t : {1, 2}) {
        const double sn = seconds[fmt::format("network/{}/threads:{}", k, t)], sg = seconds[fmt::format("gemms/{}/threads:{}", k, t)];
        out += fmt::format("| {} | {} | {:.2f} | {:.2f} | {:.2f} | {:.1f} | {:.1f} | {:.0f} % |\n", k, t, 1e3 * sn, kPoints / sn / 1e6,
                           1e3 * sg, flops / sg / 1e9, flops / sn / 1e9, 100.0 * sg / sn);
      }
    out += "\nThe share is (GEMMs alone) / (network): the rest is the sines and cosines, the elementwise products of the "
           "tangents, and the clamping and copies per block. Target (issue \"Neural SDFs\"): >= 50 % for float.\n";
    surfsup::write_file_atomic(md, out);
    fmt::print("wrote {}\n", md);
  }
  benchmark::Shutdown();
  return 0;
}
