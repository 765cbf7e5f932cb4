// bench/sdf_bench: points per second for F + grad F (Sdf::values_and_gradients) of each primitive,
// the funnel, a CSG union and the grid SDF, on 1 and 2 threads, in batches of 65536 points.
//   build/bench/sdf_bench [--md results/bench/sdf.md] [google-benchmark flags]
#include <benchmark/benchmark.h>
#include <omp.h>

#include <functional>
#include <map>
#include <random>

#include <fmt/format.h>

#include "bench/markdown_reporter.h"
#include "core/atomic_path.h"
#include "sdf/csg.h"
#include "sdf/grid_sdf.h"
#include "sdf/marching_cubes.h"
#include "sdf/primitives.h"
#include "sdf/transform.h"

namespace {
using namespace surfsup::sdf;

constexpr int kPoints = 1 << 16;

Points random_points(int n) {
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> u(-0.5, 0.5);
  Points p(n, 3);
  for (int i = 0; i < n; ++i)
    for (int k = 0; k < 3; ++k) p(i, k) = u(rng);
  return p;
}

const std::vector<std::pair<std::string, std::function<SdfPtr()>>>& shapes() {
  static const std::vector<std::pair<std::string, std::function<SdfPtr()>>> s = {
      {"sphere", [] { return std::make_shared<Sphere>(0.3); }},
      {"box", [] { return std::make_shared<Box>(Eigen::Vector3d(0.4, 0.3, 0.2)); }},
      {"cylinder", [] { return std::make_shared<Cylinder>(0.2, 0.4); }},
      {"cone", [] { return std::make_shared<Cone>(0.25, 0.4); }},
      {"capped_cone", [] { return std::make_shared<CappedCone>(0.3, 0.25, 0.1); }},
      {"torus", [] { return std::make_shared<Torus>(0.25, 0.08); }},
      {"plane", [] { return std::make_shared<Plane>(Eigen::Vector3d(0.3, 0, 1), 0.0); }},
      {"bowl", [] { return std::make_shared<Bowl>(0.3, 0.1, 0.02); }},
      {"funnel", [] { return std::make_shared<Funnel>(0.3, 0.3, 0.25, 0.06); }},
      {"funnel+transform", [] {
         return std::make_shared<Transform>(std::make_shared<Funnel>(0.3, 0.3, 0.25, 0.06), Eigen::Vector3d(0.01, 0.02, 0.03),
                                            Eigen::Vector3d(1, 0, 0), 0.2, 1.0);
       }},
      {"union(sphere,box)", [] {
         return std::make_shared<Csg>(CsgOp::kUnion,
                                      std::vector<SdfPtr>{std::make_shared<Sphere>(0.2),
                                                          std::make_shared<Box>(Eigen::Vector3d(0.5, 0.2, 0.1))});
       }},
      {"grid (torus mesh, 96^3)", [] {
         Torus t(0.25, 0.08);
         auto mesh = mesh_sdf(t, Eigen::Vector3d(-0.4, -0.4, -0.15), Eigen::Vector3d(0.4, 0.4, 0.15), 128);
         return std::static_pointer_cast<Sdf>(GridSdf::from_mesh_resolution(mesh, 96, 0.05));
       }},
  };
  return s;
}

void bm_values_and_gradients(benchmark::State& state, std::size_t shape, int threads) {
  static std::map<std::size_t, SdfPtr> cache;
  if (!cache.count(shape)) cache[shape] = shapes()[shape].second();
  const Sdf& f = *cache[shape];
  static const Points p = random_points(kPoints);
  Eigen::VectorXd F;
  Points G;
  omp_set_num_threads(threads);
  for (auto _ : state) {
    f.values_and_gradients(p, F, G);
    benchmark::DoNotOptimize(F.data());
    benchmark::DoNotOptimize(G.data());
  }
  state.SetItemsProcessed(state.iterations() * kPoints);
  state.counters["threads"] = threads;
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<char*> args;
  const std::string md = surfsup::bench::take_md_option(argc, argv, args);
  for (std::size_t s = 0; s < shapes().size(); ++s)
    for (int t : {1, 2})
      benchmark::RegisterBenchmark(fmt::format("F+grad/{}/threads:{}", shapes()[s].first, t).c_str(),
                                   bm_values_and_gradients, s, t)
          ->Unit(benchmark::kMillisecond)
          ->UseRealTime();
  int n = static_cast<int>(args.size());
  benchmark::Initialize(&n, args.data());
  surfsup::bench::CollectingReporter rep;
  benchmark::RunSpecifiedBenchmarks(&rep);
  if (!md.empty()) {
    std::map<std::string, std::array<double, 2>> rate;  // shape -> Mpts/s at 1 and 2 threads
    std::vector<std::string> order;
    for (const auto& r : rep.runs()) {
      std::string name = r.benchmark_name();
      const std::size_t at = name.rfind("/threads:");
      const std::string shape = name.substr(7, at - 7);
      const int t = std::stoi(name.substr(at + 9));  // the name ends "/threads:<t>/real_time"
      if (t < 1 || t > 2) continue;
      if (!rate.count(shape)) order.push_back(shape);
      const double per_s = kPoints * static_cast<double>(r.iterations) / r.real_accumulated_time;
      rate[shape][static_cast<std::size_t>(t - 1)] = per_s / 1e6;
    }
    std::string out = fmt::format(
        "# SDF throughput: F + grad F\n\nMillions of points per second for `Sdf::values_and_gradients` "
        "(value and exact gradient through Jet<double,3>) on batches of {} random points in [-0.5, 0.5]^3.\n\n"
        "Command: `{}`\n\nMachine: {}\n\n| surface | 1 thread (Mpts/s) | 2 threads (Mpts/s) | speed-up |\n"
        "|---|---:|---:|---:|\n",
        kPoints, surfsup::bench::command_line(argc, argv), surfsup::bench::machine_summary());
    for (const auto& s : order)
      out += fmt::format("| {} | {:.2f} | {:.2f} | {:.2f} |\n", s, rate[s][0], rate[s][1], rate[s][1] / rate[s][0]);
    surfsup::write_file_atomic(md, out);
    fmt::print("wrote {}\n", md);
  }
  benchmark::Shutdown();
  return 0;
}
