// surfsup design <problem.toml> [--resume] [-o DIR] [--max-evaluations N] [--backend B]: solves a design
// problem (design/problem.h) with the learned model, verifies the result with SPH and writes
// results/<problem>/ (design/run.h). Ctrl-C stops after the evaluation under way, with every
// output written; --resume continues from history.h5. A problem with a [sweep] runs every start
// (design/sweep.h).
#include <filesystem>

#include <fmt/format.h>

#include "apps/commands.h"
#include "apps/interrupt.h"
#include "core/cluster.h"
#include "core/error.h"
#include "design/optimizers.h"
#include "design/run.h"
#include "design/sweep.h"
#include "model/checkpoint.h"

namespace surfsup::apps {

void add_design_command(CLI::App& app) {
  struct Args {
    std::string problem, out;
    bool resume = false;
    int max_evaluations = -1;
    std::string backend;
  };
  auto a = std::make_shared<Args>();
  CLI::App* cmd = app.add_subcommand("design", "Optimise a shape for a design problem, verify it with SPH, write a report");
  cmd->add_option("problem", a->problem, "design problem TOML file (problems/*.toml)")->required()->check(CLI::ExistingFile);
  cmd->add_flag("--resume", a->resume, "continue the run recorded in <output>/history.h5");
  cmd->add_option("-o,--output", a->out, "output folder (default: the problem's [output] dir, results/<name>)");
  cmd->add_option("--max-evaluations", a->max_evaluations, "override [optimizer] max_evaluations")->check(CLI::NonNegativeNumber);
  cmd->add_option("--backend", a->backend,
                  "override [optimizer] backend: nlopt:<ALGORITHM>, ipopt or ceres (the file's backend options are "
                  "dropped: they belong to its own backend)");
  cmd->callback([a] {
    design::Problem p = design::load_problem(a->problem);
    if (!a->backend.empty()) {
      const auto colon = a->backend.find(':');
      p.optimizer.backend = a->backend.substr(0, colon);
      p.optimizer.algorithm = colon == std::string::npos ? (p.optimizer.backend == "nlopt" ? "LD_MMA" : "")
                                                         : a->backend.substr(colon + 1);
      p.optimizer.algorithm_where = p.optimizer.where = "--backend";
      p.optimizer.options.clear();
      design::make_optimizer(p.optimizer, static_cast<int>(p.design.linear.size()), design::rollout_rows(p));
    }
    if (a->max_evaluations >= 0) p.optimizer.max_evaluations = a->max_evaluations;
    if (!a->out.empty()) p.output.dir = a->out;
    if (!std::filesystem::exists(p.checkpoint))
      fail("{}: model.checkpoint: {} does not exist (train a model first, see README)", p.checkpoint_where,
           p.checkpoint.string());
    if (!p.sweep && cluster::size() > 1)
      fail("{}: a problem without [sweep] is one optimisation, which does not divide over {} MPI ranks (run it "
           "without mpirun, or add a [sweep])", a->problem, cluster::size());
    const model::Model<float> m = model::load_model(p.checkpoint);
    design::check_against_model(p, m.config());
    const SigintScope sigint;
    design::RunOptions o;
    o.resume = a->resume;
    o.interrupt = sigint.flag();
    if (p.sweep) {
      const design::SweepSummary s = design::run_sweep(p, m, o);
      if (cluster::is_root())
        fmt::print("{}: {} starts; best start {} (J = {:.6g}); table {}\n", p.name, s.starts.size(), s.best_start,
                 s.best_J, (s.dir / "sweep.md").string());
    } else {
      const design::RunSummary s = design::run_design(p, m, o);
      fmt::print("{}: {} ({}) after {} evaluations; J {:.6g} -> {:.6g} (model)", p.name, to_string(s.status), s.message,
                 s.evaluations, s.J_initial, s.J_final);
      if (s.sph.done)
        fmt::print(", {} -> {} (SPH)", design::with_stderr(s.sph.J_initial, s.sph.J_initial_stderr),
                   design::with_stderr(s.sph.J_final, s.sph.J_final_stderr));
      fmt::print("; results in {}\n", s.dir.string());
    }
    if (sigint.interrupted() && cluster::is_root()) fmt::print("interrupted: every result so far is written; continue with --resume\n");
  });
}

}  // namespace surfsup::apps
