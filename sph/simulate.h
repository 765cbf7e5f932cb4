#pragma once
// `surfsup simulate`: runs a scene file with the DFSPH solver and writes its trajectory (HDF5,
// sph/trajectory.h), optionally ParaView files (one .vtp per written frame + a .pvd collection)
// and PNG pictures of the fluid and the surfaces. Progress on stderr (core/progress.h).
// A run that goes non-finite stops there; the frames so far are written and the status is
// recorded (and returned), it is not an error.
#include <filesystem>
#include <optional>

#include "sph/dfsph.h"

namespace surfsup::sph {

struct SimulateResult {
  RunStatus status = RunStatus::kOk;
  int frames = 0;               // frames written (incl. the initial one)
  int particles = 0;
  std::int64_t steps = 0;       // solver time steps
  double wall_seconds = 0.0;    // solver time (excl. volume maps and output)
  double max_avg_density_error = 0.0;
};

SimulateResult run_simulate(const std::filesystem::path& scene, const std::filesystem::path& out_h5,
                            const std::optional<std::filesystem::path>& vtk_dir,
                            const std::optional<std::filesystem::path>& png_dir);

}  // namespace surfsup::sph
