// surfsup simulate <scene.toml> -o out.h5 [--vtk DIR] [--png DIR]: one ground-truth SPH trajectory.
#include <fmt/format.h>

#include "apps/commands.h"
#include "sph/simulate.h"

namespace surfsup::apps {

void add_simulate_command(CLI::App& app) {
  struct Args {
    std::string scene, out, vtk, png;
  };
  auto a = std::make_shared<Args>();
  CLI::App* cmd = app.add_subcommand("simulate", "Simulate a scene with the DFSPH ground truth and write its trajectory");
  cmd->add_option("scene", a->scene, "scene TOML file")->required()->check(CLI::ExistingFile);
  cmd->add_option("-o,--output", a->out, "trajectory file (HDF5)")->required();
  cmd->add_option("--vtk", a->vtk, "folder for ParaView files (frame_*.vtp + trajectory.pvd)");
  cmd->add_option("--png", a->png, "folder for PNG pictures of the frames");
  cmd->callback([a] {
    auto opt = [](const std::string& s) { return s.empty() ? std::nullopt : std::optional<std::filesystem::path>(s); };
    const sph::SimulateResult r = sph::run_simulate(a->scene, a->out, opt(a->vtk), opt(a->png));
    fmt::print("{}: {} frames, {} steps in {:.2f} s ({:.3g} particle-steps/s), status {}, max mean density error {:.2e}\n",
               a->out, r.frames, r.steps, r.wall_seconds,
               r.wall_seconds > 0 ? static_cast<double>(r.particles) * static_cast<double>(r.steps) / r.wall_seconds : 0.0,
               to_string(r.status), r.max_avg_density_error);
  });
}

}  // namespace surfsup::apps
