// surfsup probe --model M [--wall z+] [--speeds 1,3,5] [--distances ...]: the model's answer to
// one lone particle flying at a container wall. The history is a ballistic flight under
// g = (0, 0, -9.81) m/s^2 (the datasets' gravity) at the given speed along the wall's outward
// normal, through the centre of the wall, ending at each given distance from it (negative:
// beyond it); printed is the predicted acceleration along the normal, in units of |g| (a particle
// flying freely has -1 along z, the ceiling's normal; the SPH ground truth stops spray at its
// walls within 2-3 frames, about -50 g at 5 m/s). SURFSUP runs without a surface unless --surface
// names one (a surface TOML file, sdf/surface_toml.h: its F and grad F at the particle become the
// node's SDF features, e.g. to see whether a far obstacle changes free flight); the GNS baseline
// gets one surface particle at the centre of the opposite wall, out of reach.
// --height H (side walls only): the particle slides along the floor at H m above it instead (its
// height constant over the history, as if the floor held it), into the corner of wall and floor.
#include <memory>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "apps/commands.h"
#include "core/error.h"
#include "model/checkpoint.h"
#include "model/simulator.h"
#include "sdf/surface_toml.h"

namespace surfsup::apps {
namespace {

struct Args {
  std::string model, wall = "z+", surface;
  double height = -1.0;  // m above the floor; < 0: the ballistic flight through the centre line
  std::vector<double> speeds{1.0, 3.0, 5.0};
  std::vector<double> distances{0.2, 0.1, 0.06, 0.03, 0.01, 0.0, -0.02, -0.05};
};

void run(const Args& a) {
  const auto m = model::load_model(a.model);
  const model::ModelConfig& c = m.config();
  if (a.wall.size() != 2 || a.wall[0] < 'x' || a.wall[0] > 'z' || (a.wall[1] != '+' && a.wall[1] != '-'))
    fail("--wall: '{}' is not one of x-, x+, y-, y+, z- or z+", a.wall);
  const int axis = a.wall[0] - 'x';
  const double side = a.wall[1] == '+' ? 1.0 : -1.0;
  const Eigen::Vector3d lo = c.features.container_lo, hi = c.features.container_hi;
  const Eigen::Vector3d centre = 0.5 * (lo + hi);
  const double wall = side > 0 ? hi[axis] : lo[axis];
  const Eigen::Vector3d g_frame = Eigen::Vector3d(0, 0, -9.81) * (c.dt * c.dt);
  const bool sliding = a.height >= 0.0;
  if (sliding && axis == 2) fail("--height: only for a side wall (x-, x+, y- or y+), not '{}'", a.wall);
  if (sliding && a.height > hi[2] - lo[2]) fail("--height: {} m is above the container ({} m high)", a.height, hi[2] - lo[2]);
  const int K = c.features.num_velocities;

  model::Positions far(1, 3);  // the baseline's one surface particle, at the opposite wall
  far.row(0) = centre.transpose();
  far(0, axis) = side > 0 ? lo[axis] : hi[axis];
  const bool baseline = c.features.mode == model::FeatureMode::kGnsBaseline;
  if (baseline && !a.surface.empty()) fail("--surface: only for a SURFSUP model; {} is a GNS baseline", a.model);
  const sdf::SdfPtr surface = a.surface.empty() ? nullptr : sdf::load_surface_file(a.surface);
  model::Simulator<float> sim(m, surface.get(), baseline ? &far : nullptr);

  const std::string path = sliding ? fmt::format("sliding along the floor {} m above it", a.height)
                                   : std::string("flying through the container's centre line");
  fmt::print("{}: a lone particle {} at the {} wall ({} = {} m){}; "
             "predicted acceleration along the wall's outward normal, in g = 9.81 m/s^2\n",
             a.model, path, a.wall, static_cast<char>('x' + axis), wall,
             a.surface.empty() ? std::string() : fmt::format(", surface {}", a.surface));
  std::string head = "| distance to the wall (m) |";
  std::string rule = "|---:|";
  for (const double v : a.speeds) {
    head += fmt::format(" {} m/s |", v);
    rule += "---:|";
  }
  fmt::print("{}\n{}\n", head, rule);
  std::vector<model::Positions> history(static_cast<std::size_t>(K + 1), model::Positions(1, 3));
  model::Positions next;
  for (const double d : a.distances) {
    std::string row = fmt::format("| {} |", d);
    for (const double v : a.speeds) {
      const double v_frame = v * c.dt;
      for (int k = 0; k <= K; ++k) {
        const double t = k - K;  // frames from now, <= 0
        Eigen::Vector3d p = centre + t * t * 0.5 * g_frame;
        if (sliding) p[2] = lo[2] + a.height;
        p[axis] = wall - side * d + side * v_frame * t + 0.5 * g_frame[axis] * t * t;
        history[static_cast<std::size_t>(k)].row(0) = p.transpose();
      }
      sim.step(history, next);
      const double a_n = side * (next(0, axis) - 2.0 * history[static_cast<std::size_t>(K)](0, axis) +
                                 history[static_cast<std::size_t>(K - 1)](0, axis));
      row += fmt::format(" {:+.2f} |", a_n / g_frame.norm());
    }
    fmt::print("{}\n", row);
  }
}

}  // namespace

void add_probe_command(CLI::App& app) {
  auto a = std::make_shared<Args>();
  CLI::App* cmd = app.add_subcommand("probe", "A model's acceleration of a lone particle flying at a container wall");
  cmd->add_option("--model", a->model, "model checkpoint (HDF5)")->required()->check(CLI::ExistingFile);
  cmd->add_option("--wall", a->wall, "x-, x+, y-, y+, z- or z+ (default: z+, the lid)");
  cmd->add_option("--surface", a->surface, "SURFSUP: a surface TOML file whose F and grad F the particle sees")
      ->check(CLI::ExistingFile);
  cmd->add_option("--height", a->height, "side walls: slide along the floor at this height (m) into the corner")
      ->check(CLI::Range(0.0, 100.0));
  cmd->add_option("--speeds", a->speeds, "speeds toward the wall, m/s")->delimiter(',')->check(CLI::Range(0.0, 100.0));
  cmd->add_option("--distances", a->distances, "distances from the wall at the current frame, m (negative: beyond)")
      ->delimiter(',')
      ->check(CLI::Range(-1.0, 10.0));
  cmd->callback([a] { run(*a); });
}

}  // namespace surfsup::apps
