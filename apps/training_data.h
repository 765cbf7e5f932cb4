#pragma once
// Loading a generated dataset (sph/dataset.h layout: <dir>/index.json, <dir>/<split>/<i>.h5) into
// memory for training and evaluation (model/training.h).
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "model/model.h"
#include "model/training.h"

namespace surfsup::apps {

struct DatasetIndex {
  std::filesystem::path dir;
  std::string name;
  double dt = 0.0, particle_radius = 0.0;
  model::DatasetStatistics stats;
  // Files of each split, relative to dir, in index order.
  std::vector<std::filesystem::path> train, valid, test;
  // Particle-frames (frames x particles) of each file of each split, as index.json lists them
  // (0 where an older index does not).
  std::vector<double> train_size, valid_size, test_size;
  const std::vector<std::filesystem::path>& split(const std::string& name) const;  // Error if unknown
  // Bytes load_split holds for the first `limit` (all if < 0) trajectories of a split: their
  // float positions (12 B per particle-frame) and, for the baseline, their surface particles.
  double load_bytes(const std::string& name, int limit, int surface_particles) const;
};

// Reads <dir>/index.json. Error naming the file if it is missing (with the generate command that
// makes it) or malformed.
DatasetIndex read_dataset_index(const std::filesystem::path& dir);
// The gravity (m/s^2) the data set's trajectories were simulated with: its first train file's
// (Error if it has none).
Eigen::Vector3d dataset_gravity(const DatasetIndex& index);

// Loads the first `limit` (all if < 0) trajectories of a split. For the GNS baseline
// (surface_particles > 0) each scene's surface is meshed by marching cubes (resolution
// `mesh_resolution` over the surface's bounds clipped to the container) and sampled with
// `surface_particles` points, seeded by the scene's index. Scenes load on both cores; progress is
// reported on stderr.
std::vector<std::shared_ptr<const model::TrainingScene>> load_split(const DatasetIndex& index, const std::string& split,
                                                                    int limit, int surface_particles,
                                                                    int mesh_resolution = 64);

// The GNS baseline's surface particles of one surface: n points uniform by area on its
// marching-cubes mesh (resolution cells along the longest side of its bounds within [lo, hi]).
model::Positions sample_surface_particles(const sdf::Sdf& surface, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi,
                                          int n, std::uint64_t seed, int resolution = 64);

}  // namespace surfsup::apps
