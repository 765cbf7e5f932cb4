// bench/sph_bench: the DFSPH benchmark scene of issue 4 — container [-0.5, 0.5]^2 x [0, 2] m, a
// fixed sphere of radius 0.25 m at (0, 0, 0.4), a water block [-0.35, 0.35]^2 x [1.0, 1.6] m
// (r = 0.025 m, 1859 particles) falling on it, 1 s simulated — on 1 and 2 threads.
//   build/bench/sph_bench [--md results/bench/sph.md] [google-benchmark flags]
// The volume maps are built once before timing (they are cached per surface) and their build
// time is reported separately.
#include <benchmark/benchmark.h>
#include <omp.h>

#include <chrono>
#include <map>

#include <fmt/format.h>

#include "bench/markdown_reporter.h"
#include "core/atomic_path.h"
#include "sdf/primitives.h"
#include "sdf/transform.h"
#include "sph/dfsph.h"

namespace {
using namespace surfsup;

struct Outcome {
  double seconds = 0, particle_steps = 0, steps = 0, avg_err = 0, max_err = 0;
};
std::map<int, Outcome> outcomes;  // by thread count
double map_seconds = 0.0;

const sdf::Aabb kContainer{Eigen::Vector3d(-0.5, -0.5, 0.0), Eigen::Vector3d(0.5, 0.5, 2.0)};
sdf::SdfPtr sphere() {
  static const sdf::SdfPtr s = std::make_shared<sdf::Transform>(std::make_shared<sdf::Sphere>(0.25),
                                                                Eigen::Vector3d(0, 0, 0.4), Eigen::Vector3d::UnitZ(), 0.0, 1.0);
  return s;
}

sph::Solver make_solver() {
  sph::SolverSettings s;
  const sph::Positions x0 = sph::block_particles(Eigen::Vector3d(-0.35, -0.35, 1.0), Eigen::Vector3d(0.35, 0.35, 1.6),
                                                 s.particle_radius);
  return sph::Solver(s, kContainer, {sphere()}, x0, sph::Positions::Zero(x0.rows(), 3));
}

void bm_drop_on_sphere(benchmark::State& state, int threads) {
  omp_set_num_threads(threads);
  Outcome o;
  for (auto _ : state) {
    state.PauseTiming();
    sph::Solver solver = make_solver();
    state.ResumeTiming();
    const auto t0 = std::chrono::steady_clock::now();
    double err_sum = 0, err_max = 0;
    for (int f = 0; f < 200; ++f) {
      const sph::FrameDiagnostics d = solver.step_frame();
      err_sum += d.avg_density_error;
      err_max = std::max(err_max, d.max_density_error);
    }
    o.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    o.steps = static_cast<double>(solver.total_steps());
    o.particle_steps = o.steps * solver.num_particles();
    o.avg_err = err_sum / 200;
    o.max_err = err_max;
  }
  outcomes[threads] = o;
  state.counters["steps"] = o.steps;
  state.counters["particle_steps_per_s"] = o.particle_steps / o.seconds;
  state.counters["avg_density_error"] = o.avg_err;
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<char*> args;
  const std::string md = surfsup::bench::take_md_option(argc, argv, args);
  {
    const auto t0 = std::chrono::steady_clock::now();
    make_solver();  // builds and caches the volume maps of the container and the sphere
    map_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }
  for (int t : {1, 2})
    benchmark::RegisterBenchmark(fmt::format("dfsph/drop_on_sphere/threads:{}", t).c_str(), bm_drop_on_sphere, t)
        ->Unit(benchmark::kSecond)
        ->Iterations(3)
        ->UseRealTime();
  bench::run_benchmarks(args);
  if (!md.empty()) {
    std::string out = fmt::format(
        "# SPH (DFSPH) benchmark: water block falling on a sphere\n\n"
        "Scene: container [-0.5, 0.5] x [-0.5, 0.5] x [0, 2] m, fixed sphere r = 0.25 m at (0, 0, 0.4), water "
        "block [-0.35, 0.35]^2 x [1.0, 1.6] m, particle radius 0.025 m (1859 particles), 1 s simulated (200 "
        "frames of 5 ms), default solver settings (CFL 0.4, density error 0.01 %, divergence error 0.1 %, "
        "XSPH 0.01, artificial viscosity alpha c = 2 m/s (nu = 0.01 m^2/s), SPlisHSPlasH's boundary sample "
        "(sph/sample_volume_map.h), warm starts). Wall time is the last of 3 runs, excluding the volume maps, which are "
        "built once per surface and cached: {:.2f} s for the container and the sphere (2 threads).\n\n"
        "Command: `{}`\n\nMachine: {}\n\n"
        "| threads | wall time (s) | time steps | particle-steps/s | mean density error | max density error |\n"
        "|---:|---:|---:|---:|---:|---:|\n",
        map_seconds, bench::command_line(argc, argv), bench::machine_summary());
    for (const auto& [t, o] : outcomes)
      out += fmt::format("| {} | {:.2f} | {:.0f} | {:.3g} | {:.2e} | {:.2e} |\n", t, o.seconds, o.steps,
                         o.particle_steps / o.seconds, o.avg_err, o.max_err);
    out +=
        "\nReference (issue 4): SPlisHSPlasH 2.16 DFSPH on the same scene and machine, 0.5 - 0.6 M "
        "particle-steps/s, 2.9 - 3.7 s on 1 thread and 2.4 s on 2 threads.\n";
    write_file_atomic(md, out);
    fmt::print("wrote {}\n", md);
  }
  benchmark::Shutdown();
  return 0;
}
