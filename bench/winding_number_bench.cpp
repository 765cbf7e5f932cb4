// bench/winding_number_bench: generalised winding numbers of an open, multi-part mesh (the sign of
// the DeepSDF samples of furniture models, sdf/signed_samples.h): the exact brute-force sum against
// the fast tree (sdf/winding_number.h) at beta = 2, 3, 4, on one thread, with the tree's largest
// and mean error against the exact values and the points that change side of w = 1/2.
//   build/bench/winding_number_bench [--md results/bench/winding_number.md] [google-benchmark flags]
#include <benchmark/benchmark.h>
#include <omp.h>

#include <map>

#include <fmt/format.h>

#include "bench/markdown_reporter.h"
#include "core/atomic_path.h"
#include "sdf/csg.h"
#include "sdf/marching_cubes.h"
#include "sdf/primitives.h"
#include "sdf/signed_samples.h"
#include "sdf/transform.h"
#include "sdf/winding_number.h"

namespace {
using namespace surfsup::sdf;

constexpr int kPoints = 5000;

// A chair-like soup: a torus and a box overlapping (self-intersecting as a union of two closed
// meshes), with the box's top cut off (open), about 30k faces.
const surfsup::io::TriangleMesh& mesh() {
  static const surfsup::io::TriangleMesh m = [] {
    const Torus t(0.25, 0.08);
    const surfsup::io::TriangleMesh a = mesh_sdf(t, Eigen::Vector3d(-0.4, -0.4, -0.15), Eigen::Vector3d(0.4, 0.4, 0.15), 110);
    const Box b(Eigen::Vector3d(0.15, 0.15, 0.3));
    const surfsup::io::TriangleMesh c = mesh_sdf(b, Eigen::Vector3d(-0.2, -0.2, -0.35), Eigen::Vector3d(0.2, 0.2, 0.35), 70);
    surfsup::io::TriangleMesh out;
    out.vertices.resize(a.vertices.rows() + c.vertices.rows(), 3);
    out.vertices << a.vertices, c.vertices;
    std::vector<Eigen::Index> keep;
    for (Eigen::Index f = 0; f < c.faces.rows(); ++f)
      if (c.vertices(c.faces(f, 0), 2) < 0.29 || c.vertices(c.faces(f, 1), 2) < 0.29) keep.push_back(f);
    out.faces.resize(a.faces.rows() + static_cast<Eigen::Index>(keep.size()), 3);
    out.faces.topRows(a.faces.rows()) = a.faces;
    for (std::size_t i = 0; i < keep.size(); ++i)
      out.faces.row(a.faces.rows() + static_cast<Eigen::Index>(i)) =
          c.faces.row(keep[i]).array() + static_cast<int>(a.vertices.rows());
    return out;
  }();
  return m;
}

const Points& points() {
  static const Points p = uniform_box(kPoints, Eigen::Vector3d(-0.45, -0.45, -0.4), Eigen::Vector3d(0.45, 0.45, 0.4), 5);
  return p;
}

void bm_exact(benchmark::State& state) {
  omp_set_num_threads(1);
  Eigen::VectorXd w;
  for (auto _ : state) {
    winding_numbers(mesh(), points(), w);
    benchmark::DoNotOptimize(w.data());
  }
  state.SetItemsProcessed(state.iterations() * kPoints);
}

void bm_tree(benchmark::State& state, double beta) {
  omp_set_num_threads(1);
  Eigen::VectorXd w;
  for (auto _ : state) {
    const WindingNumberTree tree(mesh(), beta);  // the build is counted: signed_distances builds one per call
    tree.evaluate(points(), w);
    benchmark::DoNotOptimize(w.data());
  }
  state.SetItemsProcessed(state.iterations() * kPoints);
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<char*> args;
  const std::string md = surfsup::bench::take_md_option(argc, argv, args);
  const std::vector<double> betas = {2.0, 3.0, 4.0};
  benchmark::RegisterBenchmark("winding/exact", bm_exact)->Unit(benchmark::kMillisecond)->UseRealTime();
  for (double b : betas)
    benchmark::RegisterBenchmark(fmt::format("winding/tree/beta:{}", b).c_str(), bm_tree, b)
        ->Unit(benchmark::kMillisecond)
        ->UseRealTime();
  surfsup::bench::CollectingReporter rep = surfsup::bench::run_benchmarks(args);
  if (!md.empty()) {
    std::map<std::string, double> seconds;  // per call
    for (const auto& r : rep.runs())
      seconds[r.benchmark_name()] = r.real_accumulated_time / static_cast<double>(r.iterations);
    omp_set_num_threads(1);
    Eigen::VectorXd exact;
    winding_numbers(mesh(), points(), exact);
    const double t_exact = seconds["winding/exact/real_time"];
    std::string out = fmt::format(
        "# Winding numbers: exact sum against the fast tree\n\n"
        "{} points uniform in the box around an open, self-intersecting soup of {} triangles (a torus "
        "through a box without its top), one thread; the tree's time includes building it.\n\n"
        "Command: `{}`\n\nMachine: {}\n\n"
        "| method | ms per call | speed-up | max abs error | mean abs error | points that change side |\n"
        "|---|---:|---:|---:|---:|---:|\n| exact | {:.1f} | 1 | 0 | 0 | 0 |\n",
        kPoints, mesh().faces.rows(), surfsup::bench::command_line(argc, argv), surfsup::bench::machine_summary(),
        1e3 * t_exact);
    for (double b : betas) {
      Eigen::VectorXd w;
      WindingNumberTree(mesh(), b).evaluate(points(), w);
      int flips = 0;
      for (Eigen::Index i = 0; i < w.size(); ++i) flips += (w[i] > 0.5) != (exact[i] > 0.5);
      const double t = seconds[fmt::format("winding/tree/beta:{}/real_time", b)];
      out += fmt::format("| tree, beta = {} | {:.1f} | {:.0f} | {:.1e} | {:.1e} | {} |\n", b, 1e3 * t, t_exact / t,
                         (w - exact).cwiseAbs().maxCoeff(), (w - exact).cwiseAbs().mean(), flips);
    }
    surfsup::write_file_atomic(md, out);
    fmt::print("wrote {}\n", md);
  }
  benchmark::Shutdown();
  return 0;
}
