// surfsup contact <traj.h5> [--above Z] [--csv FILE]: contact statistics of a trajectory (how close
// particle centres come to the floor, the side walls and the surfaces; centre of mass; water up
// high), as issue 20's comparison with SPlisHSPlasH tabulates them (sph/contact_stats.h).
#include <fmt/format.h>

#include <limits>

#include "apps/commands.h"
#include "core/atomic_path.h"
#include "sph/contact_stats.h"

namespace surfsup::apps {

void add_contact_command(CLI::App& app) {
  struct Args {
    std::string traj, csv;
    double above = 1.0, settled = 0.5, impact = 0.3;
  };
  auto a = std::make_shared<Args>();
  CLI::App* cmd = app.add_subcommand("contact", "Contact statistics of a trajectory: standoff from every solid, centre of mass");
  cmd->add_option("trajectory", a->traj, "trajectory file (HDF5)")->required()->check(CLI::ExistingFile);
  cmd->add_option("--above", a->above, "height (m) for the share of water above it")->capture_default_str();
  cmd->add_option("--settled", a->settled, "time (s) after which floor and walls are read")->capture_default_str();
  cmd->add_option("--impact", a->impact, "time (s) after which the surface is read")->capture_default_str();
  cmd->add_option("--csv", a->csv, "write the per-frame series as CSV");
  cmd->callback([a] {
    const sph::Trajectory t = sph::read_trajectory(a->traj);
    const auto s = sph::contact_series(t, a->above);
    using F = sph::ContactFrame;
    const double end = s.back().time;
    fmt::print("{}: {} particles, {} frames to {:.3f} s\n", a->traj, t.num_particles(), t.num_frames(), end);
    fmt::print("floor: lowest particle centre after {} s      {:.4f} m (1st percentile {:.4f})\n", a->settled,
               sph::min_after(s, a->settled, &F::floor_min), sph::min_after(s, a->settled, &F::floor_p01));
    if (std::isfinite(s.front().surface_min))
      fmt::print("surface: smallest F of a particle centre after {} s  {:.4f} m\n", a->impact,
                 sph::min_after(s, a->impact, &F::surface_min));
    fmt::print("side walls: largest x after {} s             {:.4f} m (smallest wall distance {:.4f})\n", a->settled,
               sph::max_after(s, a->settled, &F::max_x), sph::min_after(s, a->settled, &F::wall_min));
    fmt::print("centre of mass z:");
    for (double time = 0.1; time <= end + 1e-9; time += 0.1) fmt::print(" {:.1f} s {:.3f}", time, sph::at_time(s, time).com_z);
    fmt::print("\nwater above z = {} m at {:.1f} s: {:.1f} %\n", a->above, end, 100.0 * s.back().above);
    if (!a->csv.empty()) {
      std::string out = "time,floor_min,floor_p01,wall_min,max_x,surface_min,com_z,above,kinetic\n";
      for (const auto& c : s)
        out += fmt::format("{:.4f},{:.6g},{:.6g},{:.6g},{:.6g},{:.6g},{:.6g},{:.6g},{:.6g}\n", c.time, c.floor_min, c.floor_p01,
                           c.wall_min, c.max_x, c.surface_min, c.com_z, c.above, c.kinetic);
      write_file_atomic(a->csv, out);
    }
  });
}

}  // namespace surfsup::apps
