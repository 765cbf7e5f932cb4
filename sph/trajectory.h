#pragma once
// One simulated trajectory in HDF5 (schema "surfsup.trajectory", version 1):
//   /positions                 float32 [frames, particles, 3] (gzip), frame k at time k dt,
//                              row p = particle id p
//   /times                     float64 [frames]
//   /diagnostics/{avg_density_error, max_density_error}   float64 [frames] (relative, >= 0)
//   /diagnostics/{steps, pressure_iterations, divergence_iterations, pushed_out}  int32 [frames]
//                              (per frame; frame 0, the initial state, has zero steps)
//   /surface                   string: TOML ("[surface]" tree) of the rigid surfaces, their union
//                              if several; absent if there are none. sdf::parse_surface rebuilds it.
//   root attributes: dt, particle_radius, rest_density, container_min, container_max, gravity,
//     seed, num_surfaces, status, software_version, and the solver settings cfl, viscosity_xsph,
//     max_density_error, max_divergence_error, particle_volume, support_radius, solver ("DFSPH"),
//     boundary ("volume maps (Bender et al. 2019)").
#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "io/hdf5.h"
#include "sph/dfsph.h"
#include "sph/scene.h"

namespace surfsup::sph {

struct Trajectory {
  io::Tensor3f positions;  // [frames, particles, 3]
  std::vector<double> times;
  std::vector<double> avg_density_error, max_density_error;
  std::vector<std::int32_t> steps, pressure_iterations, divergence_iterations, pushed_out;
  std::string surface_toml;  // empty: no surfaces
  int num_surfaces = 0;
  SolverSettings settings;
  Eigen::Vector3d container_min = Eigen::Vector3d::Zero(), container_max = Eigen::Vector3d::Zero();
  std::int64_t seed = 0;
  std::string status = "ok";
  std::string software_version;
  // Who made the positions: "DFSPH" (the ground truth) or a learned model's description.
  std::string solver = "DFSPH";

  int num_frames() const { return static_cast<int>(positions.dims[0]); }
  int num_particles() const { return static_cast<int>(positions.dims[1]); }
  // Particle i's position at frame f (m). No bounds check.
  Eigen::Vector3d position(int frame, int i) const {
    const float* p = positions.data.data() + (static_cast<std::size_t>(frame) * positions.dims[1] + i) * 3;
    return {p[0], p[1], p[2]};
  }
  // The rigid surfaces (their union) rebuilt from surface_toml; null if there are none. Error if the
  // text does not parse.
  // Files the stored tree names are relative to the working directory (see trajectory.cpp).
  sdf::SdfPtr surface() const;
  // Appends the solver's current positions, time and the frame's diagnostics.
  void append(const Solver& solver, const FrameDiagnostics& d);
};

// An empty trajectory carrying the scene's metadata (surfaces as TOML, settings, container, seed,
// software version), with the solver's current state appended as frame 0.
Trajectory start_trajectory(const Scene& scene, const Solver& solver);

inline constexpr const char* kTrajectorySchema = "surfsup.trajectory";
inline constexpr int kTrajectoryVersion = 1;

// Writes atomically. Error on inconsistent sizes or I/O failure.
void write_trajectory(const std::filesystem::path& path, const Trajectory& t);
// Error naming the file on a wrong schema, missing datasets or inconsistent sizes.
Trajectory read_trajectory(const std::filesystem::path& path);

}  // namespace surfsup::sph
