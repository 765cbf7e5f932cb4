// bench/volume_map_bench: one volume map's build (sph/volume_map.h) with the shared fine lattice
// and with direct quadrature, for the surfaces a dataset scene needs: the 1 x 1 x 2 m container
// (built once per dataset and cached) and a primitive, a CSG union and a funnel placed as the
// datasets place them (built once per scene). Solver defaults: particle radius 0.025 m, node
// spacing 0.025 m, support 0.1 m, solids grown by r / 2. One thread, as each of `generate`'s
// workers builds its maps.
//   build/bench/volume_map_bench [--md results/bench/volume_map.md] [google-benchmark flags]
#include <benchmark/benchmark.h>
#include <omp.h>

#include <chrono>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include <fmt/format.h>

#include "bench/markdown_reporter.h"
#include "core/atomic_path.h"
#include "sdf/csg.h"
#include "sdf/primitives.h"
#include "sdf/transform.h"
#include "sph/dfsph.h"
#include "sph/volume_map.h"

namespace {
using namespace surfsup;
using Quadrature = sph::VolumeMap::Quadrature;

const sdf::Aabb kContainer{Eigen::Vector3d(0.0, 0.0, 0.0), Eigen::Vector3d(1.0, 1.0, 2.0)};

sdf::SdfPtr placed(sdf::SdfPtr s) {
  return std::make_shared<sdf::Transform>(std::move(s), Eigen::Vector3d(0.5, 0.5, 0.4), Eigen::Vector3d(0.3, -0.5, 0.8),
                                          0.7, 1.0);
}

struct Surface {
  std::string name, what;
  sdf::SdfPtr sdf;
};
std::vector<Surface> surfaces() {
  return {
      {"container", "the container, 1 x 1 x 2 m (exact)", std::make_shared<sdf::Container>(kContainer.lo, kContainer.hi)},
      {"box", "a rotated box 0.3 x 0.25 x 0.2 m (exact; primshapes)", placed(std::make_shared<sdf::Box>(Eigen::Vector3d(0.3, 0.25, 0.2)))},
      {"union", "a sphere r = 0.15 m and a cylinder r = 0.08 m, h = 0.4 m (a bound; prim_unions)",
       std::make_shared<sdf::Csg>(sdf::CsgOp::kUnion,
                                  std::vector<sdf::SdfPtr>{placed(std::make_shared<sdf::Sphere>(0.15)),
                                                           placed(std::make_shared<sdf::Cylinder>(0.08, 0.4))})},
      {"funnel", "a funnel R = 0.3, H = 0.3, r1 = 0.25, r2 = 0.06 m (a bound; funnels)",
       placed(std::make_shared<sdf::Funnel>(0.3, 0.3, 0.25, 0.06))},
  };
}

struct Outcome {
  double seconds = 0;
  long long evaluations = 0;
  int integrated = 0;
};
std::map<std::pair<std::string, std::string>, Outcome> outcomes;  // by (surface, quadrature)

void bm_build(benchmark::State& state, const Surface& s, Quadrature q, const std::string& how) {
  omp_set_num_threads(1);
  const sph::SolverSettings set;
  const sph::CubicKernel kernel(set.support());
  Outcome o;
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    const sph::VolumeMap map(s.sdf, kContainer, kernel, set.particle_radius, set.boundary_offset * set.particle_radius, q);
    o.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    o.evaluations = map.quadrature_evaluations();
    o.integrated = map.integrated_nodes();
  }
  outcomes[{s.name, how}] = o;
  state.counters["F_evaluations"] = static_cast<double>(o.evaluations);
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<char*> args;
  const std::string md = surfsup::bench::take_md_option(argc, argv, args);
  static const std::vector<Surface> all = surfaces();
  for (const Surface& s : all)
    for (const auto& [how, q] : {std::pair{"shared", Quadrature::kShared}, std::pair{"direct", Quadrature::kDirect}})
      benchmark::RegisterBenchmark(fmt::format("volume_map/{}/{}", s.name, how).c_str(), bm_build, s, q, std::string(how))
          ->Unit(benchmark::kSecond)
          ->Iterations(1)
          ->UseRealTime();
  bench::run_benchmarks(args);
  if (!md.empty()) {
    std::string out = fmt::format(
        "# Volume map build: shared fine lattice against direct quadrature\n\n"
        "One map (`sph/volume_map.h`) for the solver's defaults (particle radius 0.025 m, node spacing 0.025 m, "
        "support 0.1 m, solid grown by r / 2) over the datasets' container [0, 1] x [0, 1] x [0, 2] m, on one "
        "thread as each `generate` worker builds its maps. Direct quadrature evaluates F at every point of every "
        "integrated node's kernel ball; the shared fine lattice tabulates F once and evaluates it only near the "
        "indicator's ramp. The two give bitwise the same map (`VolumeMap.SharedLatticeGivesBitwiseTheDirectQuadrature`). "
        "F evaluations count the quadrature's own, not the fine lattice's; the ratio is measured in this run.\n\n"
        "Command: `{}`\n\nMachine: {}\n\n"
        "| surface | integrated nodes | direct (s) | shared (s) | direct / shared | F evaluations, direct | shared |\n"
        "|---|---:|---:|---:|---:|---:|---:|\n",
        bench::command_line(argc, argv), bench::machine_summary());
    for (const Surface& s : all) {
      const Outcome& d = outcomes[{s.name, "direct"}];
      const Outcome& sh = outcomes[{s.name, "shared"}];
      out += fmt::format("| {} | {} | {:.3f} | {:.3f} | {:.1f} | {} | {} |\n", s.what, d.integrated, d.seconds, sh.seconds,
                         d.seconds / sh.seconds, d.evaluations, sh.evaluations);
    }
    write_file_atomic(md, out);
    fmt::print("wrote {}\n", md);
  }
  benchmark::Shutdown();
  return 0;
}
