#include "sph/simulate.h"

#include <chrono>

#include <fmt/format.h>

#include "core/progress.h"
#include "io/png.h"
#include "io/vtk.h"
#include "sdf/grid_sdf.h"
#include "sdf/primitives.h"
#include "sdf/render.h"
#include "sph/scene.h"
#include "sph/trajectory.h"

namespace surfsup::sph {
namespace fs = std::filesystem;


SimulateResult run_simulate(const fs::path& scene_path, const fs::path& out_h5, const std::optional<fs::path>& vtk_dir,
                            const std::optional<fs::path>& png_dir) {
  const Scene scene = load_scene(scene_path);
  Positions x0, v0;
  scene.initial_state(x0, v0);
  fmt::print(stderr, "{}: {} particles, {} surface(s), {} frames of {} s; building volume maps\n",
             scene_path.string(), x0.rows(), scene.surfaces.size(), scene.num_frames(), scene.settings.frame_dt);
  Solver solver(scene.settings, scene.container, scene.surfaces, x0, v0);

  Trajectory traj = start_trajectory(scene, solver);
  const sdf::SdfPtr surface = scene.surface_union();

  std::vector<std::pair<double, std::string>> vtk_frames;
  // The picture shows the surfaces (or, if none, the floor) with the particles; a neural surface
  // from a grid of its values, 128 cells along the container (sampled only if pictures are asked for).
  const sdf::SdfPtr shown = !png_dir ? nullptr
                            : surface ? sdf::sampled_if_costly(surface, scene.container, 128)
                                      : std::make_shared<sdf::Plane>(Eigen::Vector3d::UnitZ(), scene.container.lo.z() - 1e-3);
  auto write_outputs = [&](int frame) {
    if (vtk_dir && frame % scene.output.vtk_every == 0) {
      const std::string name = fmt::format("frame_{:05d}.vtp", frame);
      io::PointData pd;
      pd.vectors.emplace_back("velocity", solver.velocities().cast<float>());
      io::write_vtp_points(*vtk_dir / name, solver.positions(), pd);
      vtk_frames.emplace_back(frame * scene.settings.frame_dt, name);
    }
    if (png_dir && frame % scene.output.png_every == 0) {
      sdf::RenderOptions ro;
      ro.width = scene.output.png_width;
      ro.height = scene.output.png_height;
      ro.frame = scene.container;
      ro.particles = &solver.positions();
      ro.particle_radius = scene.settings.particle_radius;
      io::write_png(*png_dir / fmt::format("frame_{:05d}.png", frame), sdf::render(*shown, ro));
    }
  };
  write_outputs(0);

  SimulateResult res;
  Progress progress("simulate", scene.num_frames());
  double solver_seconds = 0.0;
  for (int f = 1; f <= scene.num_frames(); ++f) {
    const auto t0 = std::chrono::steady_clock::now();
    const FrameDiagnostics d = solver.step_frame();
    solver_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    res.status = d.status;
    if (d.status != RunStatus::kOk) {
      traj.status = to_string(d.status);
      fmt::print(stderr, "\nsimulation stopped at frame {}: {}\n", f, to_string(d.status));
      break;
    }
    traj.append(solver, d);
    res.max_avg_density_error = std::max(res.max_avg_density_error, d.avg_density_error);
    write_outputs(f);
    progress.update(f, fmt::format("density error {:.2e}, {} steps", d.avg_density_error, solver.total_steps()));
  }
  progress.finish();
  write_trajectory(out_h5, traj);
  if (vtk_dir) io::write_pvd(*vtk_dir / "trajectory.pvd", vtk_frames);
  res.frames = traj.num_frames();
  res.particles = solver.num_particles();
  res.steps = solver.total_steps();
  res.wall_seconds = solver_seconds;
  return res;
}

}  // namespace surfsup::sph
