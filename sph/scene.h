#pragma once
// Scene files for `surfsup simulate` (TOML). Every key is listed here; unknown keys are errors,
// and every error names file:line:column and the key (as surface files do).
//
//   [container]                       # the fluid box; its walls are a boundary (required)
//   min = [-0.5, -0.5, 0.0]
//   max = [0.5, 0.5, 2.0]
//
//   [[fluid]]                         # one or more blocks of water (lattice of spacing 2r)
//   min = [-0.35, -0.35, 1.0]
//   max = [0.35, 0.35, 1.6]
//   velocity = [0, 0, 0]              # optional initial velocity (m/s)
//
//   [surface]                         # optional: one rigid surface (SDF tree, DESIGN.md) ...
//   type = "sphere"
//   radius = 0.25
//   transform = { translate = [0, 0, 0.4] }
//   # ... or [[surfaces]] tables for several (not both)
//
//   [simulation]
//   duration = 1.0                    # s, required; a whole number of frames
//   dt = 0.005                        # frame spacing (s)
//   particle_radius = 0.025           # r (m)
//   viscosity = 0.01                  # XSPH coefficient
//   artificial_viscosity = 2.0        # alpha c (m/s) of the standard viscosity, nu = alpha c 2r / 10
//   cfl = 0.4                         # dt <= cfl 2r / v_max
//   max_density_error = 1e-4          # mean relative compression (0.01 %)
//   max_divergence_error = 1e-3       # mean relative density change per step (0.1 %)
//   gravity = [0, 0, -9.81]
//   seed = 0                          # recorded in the trajectory (the dataset generator's draw)
//
//   [output]                          # optional
//   png_every = 10                    # frame stride of --png pictures
//   vtk_every = 1                     # frame stride of --vtk files
//   png_size = [640, 480]
#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <toml++/toml.h>

#include "core/toml_reader.h"
#include "sdf/sdf.h"
#include "sph/dfsph.h"

namespace surfsup::sph {

struct FluidBlock {
  Eigen::Vector3d lo, hi;
  Eigen::Vector3d velocity = Eigen::Vector3d::Zero();
};

// Parses one fluid-block table (min, max, optional velocity in m/s; unknown keys are errors).
// Error naming the key if the block is thinner than one particle diameter 2r on an axis or does
// not lie inside the container.
FluidBlock parse_fluid_block(const TomlReader& t, double particle_radius, const sdf::Aabb& container);
// Reads the solver keys viscosity, cfl, max_density_error, max_divergence_error and gravity of
// table t (each optional; range-checked, errors naming the key) into settings.
void read_solver_tolerances(const TomlReader& t, SolverSettings& settings);
// Error at container table c's "max" unless the container is wider than two kernel supports on
// every axis (settings' particle radius).
void check_container_width(const TomlReader& c, const sdf::Aabb& container, const SolverSettings& settings);
// Particles of the blocks in order (lattices of spacing 2r; ids = row indices) and their
// velocities (m/s). Overwrites x and v.
void blocks_initial_state(const std::vector<FluidBlock>& blocks, double particle_radius, Positions& x, Positions& v);

// Memory a simulation holds (sph/dfsph.h state and the trajectory kept in memory until it is
// written), for the check before work: generous upper bounds, measured on this machine's solver.
inline constexpr double kSolverBytesPerParticle = 2048;
inline constexpr double kTrajectoryBytesPerParticleFrame = 12;  // float positions
// The particles of the blocks (block_particle_count summed).
double scene_particle_count(const std::vector<FluidBlock>& blocks, double particle_radius);
// Bytes a simulation of `particles` for `frames` frames holds (solver state and trajectory).
inline double simulation_bytes(double particles, double frames) {
  return particles * (kSolverBytesPerParticle + (frames + 1) * kTrajectoryBytesPerParticleFrame);
}

struct OutputOptions {
  int png_every = 10;
  int vtk_every = 1;
  int png_width = 640;
  int png_height = 480;
};

struct Scene {
  sdf::Aabb container;
  std::vector<FluidBlock> fluid;
  std::vector<sdf::SdfPtr> surfaces;
  double duration = 0.0;
  SolverSettings settings;
  std::int64_t seed = 0;
  OutputOptions output;

  int num_frames() const;
  // All rigid surfaces as one SDF (their union), or null if there are none.
  sdf::SdfPtr surface_union() const;  // duration / dt (frames after the initial one)
  // Initial particles of all blocks in order (ids = row indices) and their velocities.
  void initial_state(Positions& x, Positions& v) const;
};

// Error "<file>: the simulation needs about X GiB of memory (...)" if the scene's particles and
// frames would not fit in this machine's memory (core/resources.h), or if it has more than 1e9
// frames. parse_scene calls it.
void check_scene_memory(const Scene& s, const std::string& file);

// Parses a scene document (`file` names it in errors). Throws Error.
Scene parse_scene(const toml::table& doc, const std::string& file);
Scene load_scene(const std::filesystem::path& path);

}  // namespace surfsup::sph
