// surfsup rollout --model M.h5 (--scene S.toml | --data T.h5) [--steps N] -o out.h5 [--vtk DIR]
// [--png DIR] [--png-every K] [--project] [--scene-container] [--surface-particles N]: a learned rollout (model/rollout.h), written in the
// trajectory layout of the SPH output (sph/trajectory.h; attribute solver names the model). From
// a trajectory, the first num_velocities + 1 frames seed it and the metrics against the rest are
// printed; PNG frames then show the prediction (left) next to the ground truth (right).
#include <fmt/format.h>

#include "apps/commands.h"
#include "apps/learned_rollout.h"
#include "core/error.h"
#include "io/hdf5.h"
#include "io/png.h"
#include "io/vtk.h"
#include "model/checkpoint.h"
#include "model/particle_track.h"
#include "sdf/grid_sdf.h"
#include "sdf/primitives.h"
#include "sdf/render.h"

namespace surfsup::apps {
namespace fs = std::filesystem;
namespace {

struct Args {
  std::string model, scene, data, out, vtk, png;
  int steps = -1, png_every = 10, surface_particles = 0;
  bool project = false, scene_container = false;
};

io::Image side_by_side(const io::Image& a, const io::Image& b) {
  io::Image out(a.width + b.width, std::max(a.height, b.height), {255, 255, 255});
  for (int y = 0; y < a.height; ++y)
    for (int x = 0; x < a.width; ++x) out.set(x, y, a.at(x, y));
  for (int y = 0; y < b.height; ++y)
    for (int x = 0; x < b.width; ++x) out.set(a.width + x, y, b.at(x, y));
  return out;
}

// The last frames of the particle a failed rollout stopped on, beside the ground truth's when known.
void print_failed_particle(const LearnedRollout& r, const model::ModelConfig& config,
                           const std::optional<sph::Trajectory>& truth) {
  const Eigen::Index i = r.result.status.particle;
  const double g = 9.81;
  // The last count + 2 frames of the history followed by the predicted frames (frames[0] is the
  // history's last frame): count rows with their differences.
  const int count = 10;
  const int n_history = std::max(0, static_cast<int>(r.history.size()) - 1);
  const int n_total = n_history + static_cast<int>(r.result.frames.size());
  const int skip = std::max(0, n_total - count - 2);
  std::vector<model::Positions> seq;
  for (int k = skip; k < n_total; ++k)
    seq.push_back(k < n_history ? r.history[static_cast<std::size_t>(k)]
                                : r.result.frames[static_cast<std::size_t>(k - n_history)]);
  const int offset = r.first_frame - n_history + skip;  // trajectory frame of seq[0]
  auto track = model::particle_track(seq, i, count, config.dt, config.features.radius);
  for (model::TrackPoint& p : track) p.frame += offset;
  fmt::print("particle {} before it failed (frame: position m | velocity m/s | acceleration in g | neighbours within "
             "R = {} m{}{}):\n",
             i, config.features.radius, truth ? " | true position" : "",
             offset < 0 ? "; frames before 0 are the history a scene's velocities imply" : "");
  // "(x, y, z)" with each entry `width` wide, or dashes where a difference is not known.
  auto vec = [](const Eigen::Vector3d& v, double scale, int width, int precision) {
    if (!v.allFinite()) return fmt::format("({:>{}}, {:>{}}, {:>{}})", "-", width, "-", width, "-", width);
    return fmt::format("({:{}.{}f}, {:{}.{}f}, {:{}.{}f})", v[0] * scale, width, precision, v[1] * scale, width,
                       precision, v[2] * scale, width, precision);
  };
  for (const model::TrackPoint& p : track) {
    fmt::print("  {:4d}: {} | {} | {} | {:2d}", p.frame, vec(p.position, 1.0, 7, 4), vec(p.velocity, 1.0, 6, 2),
               vec(p.acceleration, 1.0 / g, 6, 1), p.neighbours);
    if (truth && p.frame < truth->num_frames()) {
      const model::Positions x = frame_of(truth->positions, p.frame);
      fmt::print(" | ({:6.3f}, {:6.3f}, {:6.3f})", x(i, 0), x(i, 1), x(i, 2));
    }
    fmt::print("\n");
  }
}

void run(const Args& a) {
  if (a.scene.empty() == a.data.empty()) fail("give exactly one of --scene and --data");
  model::Model<float> m = model::load_model(a.model);
  if (a.surface_particles > 0 && m.config().features.mode != model::FeatureMode::kGnsBaseline)
    fail("--surface-particles: {} is not a GNS baseline model", a.model);
  // With --scene-container the model runs in the input's box (hosted_in_container).
  const auto host = [&](const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
    if (a.scene_container || a.surface_particles > 0)
      m = hosted_in_container(m, a.scene_container ? lo : m.config().features.container_lo,
                              a.scene_container ? hi : m.config().features.container_hi, a.surface_particles);
  };
  model::RolloutOptions opt;
  opt.simulator.project = a.project;
  LearnedRollout r;
  std::optional<sph::Trajectory> truth;
  Eigen::Vector3d lo, hi;
  if (!a.data.empty()) {
    truth = sph::read_trajectory(a.data);
    lo = truth->container_min;
    hi = truth->container_max;
    host(lo, hi);
    check_model_matches(m.config(), truth->settings.frame_dt, truth->settings.particle_radius, lo, hi, a.data);
    r = rollout_from_trajectory(m, *truth, a.steps, opt);
  } else {
    const sph::Scene scene = sph::load_scene(a.scene);
    lo = scene.container.lo;
    hi = scene.container.hi;
    host(lo, hi);
    check_model_matches(m.config(), scene.settings.frame_dt, scene.settings.particle_radius, lo, hi, a.scene);
    r = rollout_from_scene(m, scene, a.steps, opt);
  }
  const std::string solver = fmt::format("learned: {} ({} L = {}, M = {}{})", fs::path(a.model).filename().string(),
                                         to_string(m.config().features.mode), m.config().gnn.latent,
                                         m.config().gnn.message_passing, a.project ? ", projected" : "");
  const sph::Trajectory out = to_trajectory(r, m.config(), solver, lo, hi);
  sph::write_trajectory(a.out, out);
  fmt::print("{}: {} steps, status {}, {:.2f} ms per step, {:.0f} nodes and {:.0f} edges per step\n", a.out,
             r.result.steps_run(), r.result.status.describe(), 1e3 * r.mean_step_seconds, r.mean_nodes, r.mean_edges);
  if (!r.result.status.ok() && r.result.status.particle >= 0) print_failed_particle(r, m.config(), truth);
  if (r.metrics) {
    const auto& mt = *r.metrics;
    fmt::print("vs ground truth over {} frames: mean Chamfer {:.4e} m, Chamfer surface {:.4e} m (0 added for {} frames "
               "where only the truth and {} where only the prediction is near the surface), inside {} (mean F {:.3e} m)\n",
               mt.frames, mt.mean_chamfer, mt.chamfer_surface, mt.surface_missed, mt.surface_extra, mt.inside,
               mt.mean_f_inside);
  }
  if (r.free_fall)
    fmt::print("free-fall window (frames 0-{}, nothing within R of the truth's water): centre of mass at {:.3f} g "
               "(truth {:.3f} g), mean Chamfer {:.4e} m\n",
               r.free_fall->last, r.free_fall->predicted_accel, r.free_fall->truth_accel, r.free_fall->mean_chamfer);
  if (r.free_flight.samples > 0)
    fmt::print("free flight ({} particle-frames touching nothing): acceleration along g {:.3f} g, rms error {:.3f} g\n",
               r.free_flight.samples, r.free_flight.along_g, r.free_flight.rms_error);
  if (r.truth_free_flight && r.truth_free_flight->samples > 0)
    fmt::print("ground truth free flight ({} particle-frames): along g {:.3f} g, rms error {:.3f} g\n",
               r.truth_free_flight->samples, r.truth_free_flight->along_g, r.truth_free_flight->rms_error);

  const int frames = out.num_frames();
  if (!a.vtk.empty()) {
    fs::create_directories(a.vtk);
    std::vector<std::pair<double, std::string>> list;
    for (int f = 0; f < frames; ++f) {
      const std::string name = fmt::format("frame_{:05d}.vtp", f);
      io::write_vtp_points(fs::path(a.vtk) / name, frame_of(out.positions, f), {});
      list.emplace_back(out.times[static_cast<std::size_t>(f)], name);
    }
    io::write_pvd(fs::path(a.vtk) / "rollout.pvd", list);
  }
  if (!a.png.empty()) {
    fs::create_directories(a.png);
    // A neural surface is pictured from a grid of its values, 128 cells along the container.
    const sdf::SdfPtr shown = r.surface ? sdf::sampled_if_costly(r.surface, {lo, hi}, 128)
                                        : std::make_shared<sdf::Plane>(Eigen::Vector3d::UnitZ(), lo.z() - 1e-3);
    sdf::RenderOptions ro;
    ro.width = 480;
    ro.height = 400;
    ro.frame = {lo, hi};
    ro.particle_radius = m.config().particle_radius;
    for (int f = 0; f < frames; f += a.png_every) {
      const model::Positions p = frame_of(out.positions, f);
      ro.particles = &p;
      io::Image img = sdf::render(*shown, ro);
      if (truth && f < truth->num_frames()) {
        const model::Positions q = frame_of(truth->positions, f);
        ro.particles = &q;
        img = side_by_side(img, sdf::render(*shown, ro));
      }
      io::write_png(fs::path(a.png) / fmt::format("frame_{:05d}.png", f), img);
    }
  }
}

}  // namespace

void add_rollout_command(CLI::App& app) {
  auto a = std::make_shared<Args>();
  CLI::App* cmd = app.add_subcommand("rollout", "Roll a learned model out from a scene or from a trajectory's first frames");
  cmd->add_option("--model", a->model, "model checkpoint (HDF5)")->required()->check(CLI::ExistingFile);
  cmd->add_option("--scene", a->scene, "scene TOML (initial state)")->check(CLI::ExistingFile);
  cmd->add_option("--data", a->data, "trajectory HDF5 (first frames; compared with the rest)")->check(CLI::ExistingFile);
  cmd->add_option("--steps", a->steps, "steps (default: to the trajectory's end or the scene's duration)")->check(CLI::Range(0, 1000000));
  cmd->add_option("-o,--output", a->out, "output trajectory (HDF5)")->required();
  cmd->add_option("--vtk", a->vtk, "folder for ParaView files (frame_*.vtp + rollout.pvd)");
  cmd->add_option("--png", a->png, "folder for PNG pictures (prediction | ground truth)");
  cmd->add_option("--png-every", a->png_every, "frame stride of the pictures")->check(CLI::Range(1, 100000));
  cmd->add_flag("--project", a->project, "zero-penetration projection after each step");
  cmd->add_flag("--scene-container", a->scene_container,
                "run in the scene's (or trajectory's) container even if the model was trained in another: its wall "
                "features see walls only within R");
  cmd->add_option("--surface-particles", a->surface_particles,
                  "GNS baseline: sample this many surface particles instead of the model's count")
      ->check(CLI::Range(1, 100000000));
  cmd->callback([a] { run(*a); });
}

}  // namespace surfsup::apps
