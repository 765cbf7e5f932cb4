// surfsup landscape <problem.toml> --grid SPEC [--through SUMMARY] [--sph] [--fd-step F] [-o DIR] [--resume] [--jobs N]:
// a problem's objective, metrics and adjoint gradient over a grid of one or two of its free
// parameters, or (--through a design run's summary.json) over the plane through the start and
// that run's final design, under the learned model and (--sph) the SPH ground truth
// (design/landscape.h).
// Ctrl-C stops after the points under way, with every output written; --resume continues.
#include <cmath>
#include <filesystem>

#include <fmt/format.h>
#include <omp.h>

#include "apps/commands.h"
#include "apps/interrupt.h"
#include "core/cluster.h"
#include "core/error.h"
#include "design/landscape.h"
#include "design/optimizers.h"
#include "model/checkpoint.h"

namespace surfsup::apps {

void add_landscape_command(CLI::App& app) {
  struct Args {
    std::string problem, grid, out, through;
    bool sph = false, resume = false;
    double fd_step = 0.0;
    int jobs = 0;
  };
  auto a = std::make_shared<Args>();
  CLI::App* cmd = app.add_subcommand("landscape", "Map a design problem's objective over a grid of its parameters, under the model and SPH");
  cmd->add_option("problem", a->problem, "design problem TOML file (problems/*.toml)")->required()->check(CLI::ExistingFile);
  cmd->add_option("--grid", a->grid, "axes NAME=FIRST:LAST:POINTS, one or two, comma-separated (e.g. r1=0.08:0.28:11,r2=0.02:0.12:6)")
      ->required();
  cmd->add_option("--through", a->through,
                  "a design run's summary.json: the grid is then t=FIRST:LAST:POINTS[,s=...] on the plane through the start (t = 0) and "
                  "the run's final design (t = 1), s across it (for design spaces too large for parameter axes, e.g. a DeepSDF code)")
      ->check(CLI::ExistingFile);
  cmd->add_flag("--sph", a->sph, "also simulate every point with the SPH ground truth");
  cmd->add_option("--fd-step", a->fd_step,
                  "also central differences of the model's J at +-F * (upper - lower) per axis (e.g. 0.01), to check the adjoint's sign")
      ->check(CLI::Range(0.0, 0.5));
  cmd->add_option("-o,--output", a->out, "output folder (default: <the problem's output dir>/landscape)");
  cmd->add_flag("--resume", a->resume, "keep the points recorded in <output>/landscape.h5 and compute the rest");
  cmd->add_option("--jobs", a->jobs, "points computed at once (default: the OpenMP thread count)")->check(CLI::PositiveNumber);
  cmd->callback([a] {
    const design::Problem p = design::load_problem(a->problem);
    const std::vector<design::GridAxis> axes =
        a->through.empty() ? design::parse_grid_spec(a->grid, p)
                           : design::parse_section_spec(a->grid, p, design::read_run_design(a->through, p));
    if (!std::filesystem::exists(p.checkpoint))
      fail("{}: model.checkpoint: {} does not exist (train a model first, see README)", p.checkpoint_where, p.checkpoint.string());
    const model::Model<float> m = model::load_model(p.checkpoint);
    design::LandscapeOptions o;
    o.dir = a->out.empty() ? p.output.dir / "landscape" : std::filesystem::path(a->out);
    o.sph = a->sph;
    o.resume = a->resume;
    o.fd_step = a->fd_step;
    o.workers = a->jobs > 0 ? a->jobs : omp_get_max_threads();
    const SigintScope sigint;
    o.interrupt = sigint.flag();
    const design::LandscapeSummary s = design::run_landscape(p, m, axes, o);
    if (!cluster::is_root()) return;  // under MPI rank 0 reports the merged landscape
    fmt::print("{}: {} points ({} computed, {} resumed){}", p.name, s.points.size(), s.evaluated, s.resumed,
               s.complete ? "" : ", incomplete");
    if (std::isfinite(s.rank_correlation)) fmt::print("; rank correlation model vs SPH {:.3f}", s.rank_correlation);
    if (s.sph_rank_of_model_best > 0)
      fmt::print("; the model's best point ranks {} of {} under SPH", s.sph_rank_of_model_best, s.sph_ranked);
    if (s.sph_rank_of_through > 0)
      fmt::print("; the through design ranks {} of {} under SPH", s.sph_rank_of_through, s.sph_ranked);
    if (s.gradient_sign_pairs > 0) fmt::print("; gradient signs agree in {:.1f} %", 100 * s.gradient_sign_agreement);
    fmt::print("; results in {}\n", (o.dir / "landscape.md").string());
    if (sigint.interrupted()) fmt::print("interrupted: every result so far is written; continue with --resume\n");
  });
}

}  // namespace surfsup::apps
