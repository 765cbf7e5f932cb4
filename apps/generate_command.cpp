// surfsup generate <recipe.toml> [--workers N] [--first N]: simulate a dataset (sph/dataset.h).
#include <fmt/format.h>

#include "apps/commands.h"
#include "core/cluster.h"
#include "core/error.h"
#include "sph/dataset.h"

namespace surfsup::apps {

void add_generate_command(CLI::App& app) {
  struct Args {
    std::string recipe;
    sph::GenerateOptions opt;
  };
  auto a = std::make_shared<Args>();
  CLI::App* cmd = app.add_subcommand("generate", "Simulate the scenes of a dataset recipe (resumes where it stopped)");
  cmd->add_option("recipe", a->recipe, "dataset recipe TOML (problems/datasets/*.toml)")->required()->check(CLI::ExistingFile);
  cmd->add_option("--workers", a->opt.workers, "scenes simulated at once")->check(CLI::Range(1, 64));
  cmd->add_option("--first", a->opt.only_first, "only the first N scenes of each split")->check(CLI::Range(0, 1000000));
  cmd->callback([a] {
    const sph::GenerateSummary s = sph::generate_dataset(a->recipe, a->opt);
    if (cluster::is_root())
      fmt::print("{} scenes generated, {} already there, {} failed, in {:.1f} s; index {}\n", s.generated, s.skipped,
                 s.failed, s.seconds, s.index.string());
    if (s.failed > 0) throw Error(fmt::format("{} scene(s) failed (listed above)", s.failed));
  });
}

}  // namespace surfsup::apps
