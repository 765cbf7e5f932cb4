#include "sph/trajectory.h"

#include "sdf/surface_toml.h"

#include "core/error.h"
#include "core/toml_reader.h"
#include "core/version.h"

namespace surfsup::sph {
namespace {

std::vector<double> as_vec(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }

Eigen::Vector3d as_v3(const std::vector<double>& v, const std::string& where) {
  if (v.size() != 3) fail("{}: expected 3 values, found {}", where, v.size());
  return {v[0], v[1], v[2]};
}

}  // namespace

void Trajectory::append(const Solver& solver, const FrameDiagnostics& d) {
  const auto n = static_cast<std::size_t>(solver.num_particles());
  if (positions.dims[0] == 0) positions.dims = {0, n, 3};
  if (positions.dims[1] != n) fail("trajectory: {} particles, expected {}", n, positions.dims[1]);
  const Positions& x = solver.positions();
  for (std::size_t i = 0; i < n; ++i)
    for (int k = 0; k < 3; ++k) positions.data.push_back(static_cast<float>(x(static_cast<Eigen::Index>(i), k)));
  ++positions.dims[0];
  times.push_back(d.time);
  avg_density_error.push_back(d.avg_density_error);
  max_density_error.push_back(d.max_density_error);
  steps.push_back(d.steps);
  pressure_iterations.push_back(d.pressure_iterations);
  divergence_iterations.push_back(d.divergence_iterations);
  pushed_out.push_back(d.pushed_out);
  status = to_string(d.status);
}

sdf::SdfPtr Trajectory::surface() const {
  if (surface_toml.empty()) return nullptr;
  // Files named in the stored tree (mesh, grid, neural) were resolved when the scene was read, so
  // they are relative to the working directory of that run (or absolute): a source name without a
  // folder makes the surface parser resolve them there too.
  const toml::table doc = parse_toml(surface_toml, "trajectory surface");
  return sdf::parse_surface(TomlReader(doc, "trajectory surface", "").sub("surface"));
}

Trajectory start_trajectory(const Scene& scene, const Solver& solver) {
  Trajectory t;
  if (const sdf::SdfPtr u = scene.surface_union()) t.surface_toml = sdf::surface_to_toml(*u);
  t.num_surfaces = static_cast<int>(scene.surfaces.size());
  t.settings = scene.settings;
  t.container_min = scene.container.lo;
  t.container_max = scene.container.hi;
  t.seed = scene.seed;
  t.software_version = kVersion;
  t.append(solver, FrameDiagnostics{});
  return t;
}

void write_trajectory(const std::filesystem::path& path, const Trajectory& t) {
  const std::size_t f = t.positions.dims[0];
  if (t.positions.data.size() != f * t.positions.dims[1] * 3 || t.positions.dims[2] != 3)
    fail("{}: positions hold {} values for shape [{}, {}, {}]", path.string(), t.positions.data.size(), f,
         t.positions.dims[1], t.positions.dims[2]);
  for (std::size_t m : {t.times.size(), t.avg_density_error.size(), t.max_density_error.size(), t.steps.size(),
                        t.pressure_iterations.size(), t.divergence_iterations.size(), t.pushed_out.size()})
    if (m != f) fail("{}: a per-frame series has {} entries for {} frames", path.string(), m, f);
  io::H5File file = io::H5File::create(path, kTrajectorySchema, kTrajectoryVersion);
  file.write_tensor3("positions", t.positions.data.data(), t.positions.dims, io::Compression::kGzip);
  file.write("times", t.times);
  io::Group d = file.create_group("diagnostics");
  d.write("avg_density_error", t.avg_density_error);
  d.write("max_density_error", t.max_density_error);
  d.write("steps", t.steps);
  d.write("pressure_iterations", t.pressure_iterations);
  d.write("divergence_iterations", t.divergence_iterations);
  d.write("pushed_out", t.pushed_out);
  if (!t.surface_toml.empty()) file.write_string("surface", t.surface_toml);
  const SolverSettings& s = t.settings;
  file.set_attr("dt", s.frame_dt);
  file.set_attr("particle_radius", s.particle_radius);
  file.set_attr("rest_density", s.rest_density);
  file.set_attr("container_min", as_vec(t.container_min));
  file.set_attr("container_max", as_vec(t.container_max));
  file.set_attr("gravity", as_vec(s.gravity));
  file.set_attr("seed", t.seed);
  file.set_attr("num_surfaces", t.num_surfaces);
  file.set_attr("status", t.status);
  file.set_attr("software_version", t.software_version.empty() ? std::string(kVersion) : t.software_version);
  file.set_attr("solver", t.solver);
  file.set_attr("boundary", std::string(s.boundary_model == BoundaryModel::kSample
                                            ? "volume maps: one boundary sample per particle and solid, SPlisHSPlasH's (sph/sample_volume_map.h)"
                                            : "volume maps: kernel-weighted solid volume from the SDF on a grid (sph/volume_map.h)"));
  file.set_attr("boundary_model", std::string(to_string(s.boundary_model)));
  file.set_attr("cfl", s.cfl);
  file.set_attr("viscosity_xsph", s.xsph);
  file.set_attr("artificial_viscosity", s.artificial_viscosity);
  file.set_attr("kinematic_viscosity", s.kinematic_viscosity());
  file.set_attr("boundary_offset", s.boundary_offset * s.particle_radius);
  file.set_attr("push_out_standoff", s.push_out_standoff * s.particle_radius);
  file.set_attr("boundary_support", s.boundary_support * s.particle_radius);
  file.set_attr("max_density_error", s.max_density_error);
  file.set_attr("max_divergence_error", s.max_divergence_error);
  file.set_attr("particle_volume", s.particle_volume());
  file.set_attr("support_radius", s.support());
  file.commit();
}

Trajectory read_trajectory(const std::filesystem::path& path) {
  const io::H5File file = io::H5File::open(path, kTrajectorySchema, kTrajectoryVersion);
  Trajectory t;
  t.positions = file.read_tensor3("positions");
  t.times = file.read<std::vector<double>>("times");
  const io::Group d = file.group("diagnostics");
  t.avg_density_error = d.read<std::vector<double>>("avg_density_error");
  t.max_density_error = d.read<std::vector<double>>("max_density_error");
  t.steps = d.read<std::vector<std::int32_t>>("steps");
  t.pressure_iterations = d.read<std::vector<std::int32_t>>("pressure_iterations");
  t.divergence_iterations = d.read<std::vector<std::int32_t>>("divergence_iterations");
  t.pushed_out = d.read<std::vector<std::int32_t>>("pushed_out");
  if (file.has("surface")) t.surface_toml = file.read_string("surface");
  t.settings.frame_dt = file.get_attr<double>("dt");
  t.settings.particle_radius = file.get_attr<double>("particle_radius");
  t.settings.rest_density = file.get_attr<double>("rest_density");
  t.settings.gravity = as_v3(file.get_attr<std::vector<double>>("gravity"), file.where() + " gravity");
  t.settings.cfl = file.get_attr<double>("cfl");
  t.settings.xsph = file.get_attr<double>("viscosity_xsph");
  // Files written before ground truth v2 lack these; they were made with no standard viscosity,
  // solids grown by r / 2, the boundary integral on the fluid's kernel (4r) and a push-out to 0.01 r.
  t.settings.artificial_viscosity = file.has_attr("artificial_viscosity") ? file.get_attr<double>("artificial_viscosity") : 0.0;
  t.settings.boundary_offset =
      (file.has_attr("boundary_offset") ? file.get_attr<double>("boundary_offset") : 0.5 * t.settings.particle_radius) /
      t.settings.particle_radius;
  t.settings.boundary_support =
      (file.has_attr("boundary_support") ? file.get_attr<double>("boundary_support") : 4.0 * t.settings.particle_radius) /
      t.settings.particle_radius;
  t.settings.push_out_standoff =
      (file.has_attr("push_out_standoff") ? file.get_attr<double>("push_out_standoff") : 0.01 * t.settings.particle_radius) /
      t.settings.particle_radius;
  // Files written before the sample boundary lack "boundary_model": they used the integral.
  t.settings.boundary_model = BoundaryModel::kIntegral;
  if (file.has_attr("boundary_model")) {
    const std::string b = file.get_attr<std::string>("boundary_model");
    const auto m = boundary_model_from_string(b);
    if (!m) fail("{}: unknown boundary_model \"{}\"", file.where(), b);
    t.settings.boundary_model = *m;
  }
  t.settings.max_density_error = file.get_attr<double>("max_density_error");
  t.settings.max_divergence_error = file.get_attr<double>("max_divergence_error");
  t.container_min = as_v3(file.get_attr<std::vector<double>>("container_min"), file.where() + " container_min");
  t.container_max = as_v3(file.get_attr<std::vector<double>>("container_max"), file.where() + " container_max");
  t.seed = file.get_attr<std::int64_t>("seed");
  t.num_surfaces = file.get_attr<int>("num_surfaces");
  t.status = file.get_attr<std::string>("status");
  t.software_version = file.get_attr<std::string>("software_version");
  if (file.has_attr("solver")) t.solver = file.get_attr<std::string>("solver");
  const std::size_t f = t.positions.dims[0];
  if (t.times.size() != f || t.steps.size() != f || t.avg_density_error.size() != f)
    fail("{}: {} frames of positions but {} times", path.string(), f, t.times.size());
  return t;
}

}  // namespace surfsup::sph
