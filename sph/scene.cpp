#include "sph/scene.h"

#include <cmath>

#include "core/error.h"
#include "core/resources.h"
#include "core/toml_reader.h"
#include "sdf/csg.h"
#include "sdf/surface_toml.h"

namespace surfsup::sph {
namespace {

Eigen::Vector3d vec3(const TomlReader& t, std::string_view key) {
  const std::vector<double> v = t.numbers(key, 3);
  const Eigen::Vector3d out(v[0], v[1], v[2]);
  if (!out.allFinite()) t.fail_at(key, "values must be finite");
  return out;
}

}  // namespace

double scene_particle_count(const std::vector<FluidBlock>& blocks, double particle_radius) {
  double n = 0;
  for (const FluidBlock& b : blocks) n += block_particle_count(b.lo, b.hi, particle_radius);
  return n;
}

void check_scene_memory(const Scene& s, const std::string& file) {
  const double n = scene_particle_count(s.fluid, s.settings.particle_radius);
  const double frames = std::round(s.duration / s.settings.frame_dt);
  check_fits_in_memory(simulation_bytes(n, frames),
                       fmt::format("{}: the simulation", file),
                       fmt::format("{:.3g} particles for {:.3g} frames: about {:.0f} B of solver state per particle and "
                                   "{:.0f} B per particle and frame of trajectory",
                                   n, frames, kSolverBytesPerParticle, kTrajectoryBytesPerParticleFrame));
  if (frames > 1e9) fail("{}: simulation.duration gives {:.3g} frames (at most 1e9)", file, frames);
}

sdf::SdfPtr Scene::surface_union() const {
  if (surfaces.empty()) return nullptr;
  if (surfaces.size() == 1) return surfaces[0];
  return std::make_shared<sdf::Csg>(sdf::CsgOp::kUnion, surfaces);
}

int Scene::num_frames() const { return static_cast<int>(std::lround(duration / settings.frame_dt)); }

FluidBlock parse_fluid_block(const TomlReader& b, double particle_radius, const sdf::Aabb& container) {
  b.allow_only({"min", "max", "velocity"});
  FluidBlock fb;
  fb.lo = vec3(b, "min");
  fb.hi = vec3(b, "max");
  if (!((fb.hi - fb.lo).array() >= 2.0 * particle_radius).all())
    b.fail_at("max", fmt::format("the block must be at least one particle diameter ({} m) wide on every axis",
                                 2.0 * particle_radius));
  if ((fb.lo.array() < container.lo.array()).any() || (fb.hi.array() > container.hi.array()).any())
    b.fail_at("min", "the block must lie inside the container");
  if (b.has("velocity")) fb.velocity = vec3(b, "velocity");
  return fb;
}

void read_solver_tolerances(const TomlReader& t, SolverSettings& st) {
  st.xsph = t.number_in("viscosity", st.xsph, 0.0, 1.0);
  st.artificial_viscosity = t.number_in("artificial_viscosity", st.artificial_viscosity, 0.0, 100.0);
  st.cfl = t.number_in("cfl", st.cfl, 0.01, 1.0);
  st.max_density_error = t.number_in("max_density_error", st.max_density_error, 1e-7, 0.1);
  st.max_divergence_error = t.number_in("max_divergence_error", st.max_divergence_error, 1e-7, 0.1);
  if (t.has("gravity")) st.gravity = vec3(t, "gravity");
  if (t.has("boundary")) {
    const std::string b = t.string("boundary");
    const auto m = boundary_model_from_string(b);
    if (!m) t.fail_at("boundary", fmt::format("unknown boundary model \"{}\" (sample or integral)", b));
    st.boundary_model = *m;
  }
}

void check_container_width(const TomlReader& c, const sdf::Aabb& container, const SolverSettings& st) {
  const double span = 2.0 * st.support();
  if (!((container.hi - container.lo).array() > span).all())
    c.fail_at("max", fmt::format("the container must be wider than {} m (two kernel supports) on every axis", span));
}

void blocks_initial_state(const std::vector<FluidBlock>& blocks, double particle_radius, Positions& x, Positions& v) {
  std::vector<Positions> parts;
  Eigen::Index n = 0;
  for (const auto& b : blocks) {
    parts.push_back(block_particles(b.lo, b.hi, particle_radius));
    n += parts.back().rows();
  }
  x.resize(n, 3);
  v.resize(n, 3);
  Eigen::Index at = 0;
  for (std::size_t k = 0; k < blocks.size(); ++k) {
    x.middleRows(at, parts[k].rows()) = parts[k];
    v.middleRows(at, parts[k].rows()).rowwise() = blocks[k].velocity.transpose();
    at += parts[k].rows();
  }
}

void Scene::initial_state(Positions& x, Positions& v) const {
  blocks_initial_state(fluid, settings.particle_radius, x, v);
}

Scene parse_scene(const toml::table& doc, const std::string& file) {
  const TomlReader root(doc, file, "");
  root.allow_only({"container", "fluid", "surface", "surfaces", "simulation", "output"});
  Scene s;

  const TomlReader c = root.sub("container");
  c.allow_only({"min", "max"});
  s.container.lo = vec3(c, "min");
  s.container.hi = vec3(c, "max");
  if (!((s.container.hi - s.container.lo).array() > 0.0).all()) c.fail_at("max", "must exceed min on every axis");

  const TomlReader sim = root.sub("simulation");
  sim.allow_only({"duration", "dt", "particle_radius", "viscosity", "artificial_viscosity", "cfl", "max_density_error", "max_divergence_error",
                  "gravity", "boundary", "seed"});
  SolverSettings& st = s.settings;
  s.duration = sim.number("duration");
  sim.check_range("duration", s.duration, 0.0, 1e6);
  st.frame_dt = sim.number_in("dt", st.frame_dt, 1e-5, 1.0);
  const double frames = s.duration / st.frame_dt;
  if (std::abs(frames - std::round(frames)) > 1e-9 * std::max(1.0, frames) || std::round(frames) < 1)
    sim.fail_at("duration", fmt::format("{} s is not a whole number (>= 1) of frames of dt = {} s", s.duration, st.frame_dt));
  st.particle_radius = sim.number_in("particle_radius", st.particle_radius, 1e-4, 1.0);
  read_solver_tolerances(sim, st);
  s.seed = sim.integer_or("seed", 0);
  st.min_dt = std::min(st.min_dt, 0.5 * st.frame_dt);
  check_container_width(c, s.container, st);

  if (!root.has("fluid")) root.fail_at("fluid", "missing key: at least one [[fluid]] block is required");
  for (const TomlReader& b : root.subs("fluid")) s.fluid.push_back(parse_fluid_block(b, st.particle_radius, s.container));

  check_scene_memory(s, file);

  if (root.has("surface") && root.has("surfaces")) root.fail_at("surfaces", "give either [surface] or [[surfaces]], not both");
  if (root.has("surface")) s.surfaces.push_back(sdf::parse_surface(root.sub("surface")));
  if (root.has("surfaces"))
    for (const TomlReader& t : root.subs("surfaces")) s.surfaces.push_back(sdf::parse_surface(t));

  if (root.has("output")) {
    const TomlReader o = root.sub("output");
    o.allow_only({"png_every", "vtk_every", "png_size"});
    s.output.png_every = static_cast<int>(o.integer_in("png_every", s.output.png_every, 1, 1e6));
    s.output.vtk_every = static_cast<int>(o.integer_in("vtk_every", s.output.vtk_every, 1, 1e6));
    if (o.has("png_size")) {
      const std::vector<double> sz = o.numbers("png_size", 2);
      o.check_range("png_size", sz[0], 16, 8192);
      o.check_range("png_size", sz[1], 16, 8192);
      s.output.png_width = static_cast<int>(sz[0]);
      s.output.png_height = static_cast<int>(sz[1]);
    }
  }
  return s;
}

Scene load_scene(const std::filesystem::path& path) {
  const toml::table doc = read_toml_file(path);
  return parse_scene(doc, path.string());
}

}  // namespace surfsup::sph
