#include "apps/training_data.h"

#include <tuple>

#include <atomic>

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <omp.h>

#include "core/atomic_path.h"
#include "core/error.h"
#include "core/progress.h"
#include "core/toml_reader.h"
#include "sdf/marching_cubes.h"
#include "sdf/surface_sampling.h"
#include "sdf/surface_toml.h"
#include "sph/trajectory.h"

namespace surfsup::apps {
namespace fs = std::filesystem;

const std::vector<fs::path>& DatasetIndex::split(const std::string& s) const {
  if (s == "train") return train;
  if (s == "valid") return valid;
  if (s == "test") return test;
  fail("dataset {}: no split '{}' (train, valid, test)", dir.string(), s);
}

namespace {

Eigen::Vector3d vec3(const nlohmann::json& j, const std::string& what, const fs::path& file) {
  if (!j.is_array() || j.size() != 3) fail("{}: '{}' must be an array of 3 numbers", file.string(), what);
  return {j[0].get<double>(), j[1].get<double>(), j[2].get<double>()};
}

}  // namespace

Eigen::Vector3d dataset_gravity(const DatasetIndex& index) {
  if (index.train.empty()) fail("{}: the data set has no train trajectories", index.dir.string());
  return sph::read_trajectory(index.dir / index.train.front()).settings.gravity;
}

DatasetIndex read_dataset_index(const fs::path& dir) {
  const fs::path file = dir / "index.json";
  if (!fs::exists(file))
    fail("{}: no dataset index; generate the dataset first (surfsup generate problems/datasets/<recipe>.toml)",
         file.string());
  DatasetIndex out;
  out.dir = dir;
  try {
    const nlohmann::json j = nlohmann::json::parse(read_file(file));
    out.name = j.at("name").get<std::string>();
    out.dt = j.at("dt").get<double>();
    out.particle_radius = j.at("particle_radius").get<double>();
    out.stats.vel_mean = vec3(j.at("velocity").at("mean"), "velocity.mean", file);
    out.stats.vel_std = vec3(j.at("velocity").at("std"), "velocity.std", file);
    out.stats.acc_mean = vec3(j.at("acceleration").at("mean"), "acceleration.mean", file);
    out.stats.acc_std = vec3(j.at("acceleration").at("std"), "acceleration.std", file);
    for (const auto& [name, list, sizes] : {std::tuple{"train", &out.train, &out.train_size},
                                            {"valid", &out.valid, &out.valid_size},
                                            {"test", &out.test, &out.test_size}}) {
      if (!j.at("scenes").contains(name)) continue;
      for (const auto& s : j.at("scenes").at(name)) {
        list->push_back(s.at("file").get<std::string>());
        sizes->push_back(s.contains("frames") && s.contains("particles")
                             ? s.at("frames").get<double>() * s.at("particles").get<double>()
                             : 0.0);
      }
    }
  } catch (const nlohmann::json::exception& e) {
    fail("{}: malformed dataset index: {}", file.string(), e.what());
  }
  return out;
}

double DatasetIndex::load_bytes(const std::string& name, int limit, int surface_particles) const {
  const std::vector<double>& sizes = name == "train" ? train_size : name == "valid" ? valid_size : test_size;
  (void)split(name);  // Error if unknown
  const std::size_t n = limit < 0 ? sizes.size() : std::min(sizes.size(), static_cast<std::size_t>(limit));
  double bytes = 0;
  for (std::size_t i = 0; i < n; ++i) bytes += sizes[i] * 3 * sizeof(float) + surface_particles * 3 * sizeof(double);
  return bytes;
}

model::Positions sample_surface_particles(const sdf::Sdf& surface, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi,
                                          int n, std::uint64_t seed, int resolution) {
  sdf::Aabb box = surface.bounds();
  Eigen::Vector3d blo = box.bounded() ? box.lo.cwiseMax(lo) : lo;
  Eigen::Vector3d bhi = box.bounded() ? box.hi.cwiseMin(hi) : hi;
  const Eigen::Vector3d pad = Eigen::Vector3d::Constant(0.02 * (bhi - blo).maxCoeff());
  const io::TriangleMesh mesh = sdf::mesh_sdf(surface, blo - pad, bhi + pad, resolution);
  if (mesh.faces.rows() == 0) fail("surface particles: the surface has no part inside the container");
  return sdf::sample_surface(mesh, n, seed);
}

std::vector<std::shared_ptr<const model::TrainingScene>> load_split(const DatasetIndex& index, const std::string& split,
                                                                    int limit, int surface_particles,
                                                                    int mesh_resolution) {
  const auto& files = index.split(split);
  const int n = limit < 0 ? static_cast<int>(files.size()) : std::min<int>(limit, static_cast<int>(files.size()));
  std::vector<std::shared_ptr<const model::TrainingScene>> out(static_cast<std::size_t>(n));
  std::vector<std::string> errors(static_cast<std::size_t>(n));
  std::atomic<int> done{0};
  Progress progress(fmt::format("loading {} {}", index.name, split), n);
#pragma omp parallel for schedule(dynamic, 1)
  for (int i = 0; i < n; ++i) {
    try {
      const fs::path file = index.dir / files[static_cast<std::size_t>(i)];
      sph::Trajectory t = sph::read_trajectory(file);
      auto scene = std::make_shared<model::TrainingScene>();
      scene->name = file.string();
      scene->positions = std::move(t.positions);
      if (t.surface_toml.empty()) fail("{}: the trajectory has no surface", file.string());
      const toml::table doc = parse_toml(t.surface_toml, file.string() + ":/surface");
      scene->surface = sdf::parse_surface(TomlReader(doc, file.string() + ":/surface", "").sub("surface"));
      if (surface_particles > 0)
        scene->surface_particles = sample_surface_particles(*scene->surface, t.container_min, t.container_max,
                                                            surface_particles, static_cast<std::uint64_t>(i) + 1,
                                                            mesh_resolution);
      out[static_cast<std::size_t>(i)] = std::move(scene);
    } catch (const std::exception& e) {
      errors[static_cast<std::size_t>(i)] = e.what();
    }
    const int d = ++done;
    if (omp_get_thread_num() == 0) progress.update(d);
  }
  progress.finish();
  for (const auto& e : errors)
    if (!e.empty()) fail("loading {} split '{}': {}", index.dir.string(), split, e);
  return out;
}

}  // namespace surfsup::apps
