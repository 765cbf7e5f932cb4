#include "sph/dataset.h"

#include <omp.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <map>
#include <mutex>
#include <numbers>
#include <random>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "core/atomic_path.h"
#include "core/cluster.h"
#include "core/error.h"
#include "core/progress.h"
#include "core/toml_reader.h"
#include "core/version.h"
#include "sdf/csg.h"
#include "sdf/primitives.h"
#include "sdf/surface_toml.h"
#include "sdf/transform.h"
#include "sph/trajectory.h"

namespace surfsup::sph {
namespace fs = std::filesystem;

struct DatasetRecipe {
  std::string file, name;
  fs::path output;
  std::uint64_t seed = 0;
  int frames = 0;
  double radius = 0.025;
  std::vector<std::pair<std::string, int>> splits;
  sdf::Aabb container;
  // Fluid: one set per split (the [fluid] keys, overridden per split by [fluid.<split>]).
  struct Fluid {
    Eigen::Vector3d size_min, size_max;
    double bottom_lo = 0, bottom_hi = 0, offset = 0;
    bool above_surface = false;  // bottom measured from the surface's top (height_above) instead
    double above_lo = 0, above_hi = 0;
    bool moving = false;  // velocity_min / velocity_max given
    Eigen::Vector3d velocity_min = Eigen::Vector3d::Zero(), velocity_max = Eigen::Vector3d::Zero();
    int blocks_lo = 1, blocks_hi = 1;
  };
  std::map<std::string, Fluid> split_fluid;  // per split in `splits`
  std::string kind;
  std::vector<std::string> types;
  std::vector<sdf::SdfPtr> files;  // kind "files": the surfaces, loaded once (shared read-only)
  bool on_floor = false;
  Eigen::Vector3d pos_min, pos_max;
  bool rotate = true;
  // type -> (key -> [lo, hi])
  std::map<std::string, std::vector<std::pair<std::string, std::array<double, 2>>>> ranges;
};

namespace {

Eigen::Vector3d vec3(const TomlReader& r, std::string_view key) {
  auto v = r.numbers(key, 3);
  return {v[0], v[1], v[2]};
}

std::array<double, 2> range2(const TomlReader& r, std::string_view key) {
  auto v = r.numbers(key, 2);
  if (!(v[0] <= v[1])) r.fail_at(key, fmt::format("range [{}, {}] has lower > upper", v[0], v[1]));
  return {v[0], v[1]};
}

// The fluid keys of table f over `base` (every key optional when !top; at the top size_min,
// size_max, offset and one of bottom / height_above are required). Ranges are checked with errors
// naming the key. A table at the top may hold per-split tables (train, valid, test).
DatasetRecipe::Fluid parse_fluid(const TomlReader& f, DatasetRecipe::Fluid F, bool top) {
  std::vector<std::string> keys{"size_min", "size_max", "bottom", "height_above", "offset", "velocity_min", "velocity_max",
                                "blocks"};
  if (top) keys.insert(keys.end(), {"train", "valid", "test"});
  f.allow_only(keys);
  if (top || f.has("size_min")) F.size_min = vec3(f, "size_min");
  if (top || f.has("size_max")) F.size_max = vec3(f, "size_max");
  for (int k = 0; k < 3; ++k)
    if (!(F.size_min(k) > 0.0 && F.size_min(k) <= F.size_max(k)))
      f.fail_at(f.has("size_max") ? "size_max" : "size_min", "needs 0 < size_min <= size_max on every axis");
  if (f.has("bottom") && f.has("height_above")) f.fail_at("height_above", "give either bottom or height_above, not both");
  if (f.has("bottom")) {
    const auto b = range2(f, "bottom");
    F.above_surface = false;
    F.bottom_lo = b[0];
    F.bottom_hi = b[1];
  } else if (f.has("height_above")) {
    const auto b = range2(f, "height_above");
    if (!(b[0] >= 0.0)) f.fail_at("height_above", fmt::format("range [{}, {}] must not be negative", b[0], b[1]));
    F.above_surface = true;
    F.above_lo = b[0];
    F.above_hi = b[1];
  } else if (top) {
    f.fail_at("bottom", "missing key: give bottom (height of the block's bottom face) or height_above (above the surface's top)");
  }
  if (top || f.has("offset")) F.offset = f.number("offset");
  f.check_range("offset", F.offset, 0.0, 10.0);
  if (f.has("velocity_min") != f.has("velocity_max"))
    f.fail_at(f.has("velocity_min") ? "velocity_min" : "velocity_max", "give both velocity_min and velocity_max");
  if (f.has("velocity_min")) {
    F.moving = true;
    F.velocity_min = vec3(f, "velocity_min");
    F.velocity_max = vec3(f, "velocity_max");
    for (int k = 0; k < 3; ++k) {
      f.check_range("velocity_min", F.velocity_min(k), -10.0, 10.0);
      f.check_range("velocity_max", F.velocity_max(k), -10.0, 10.0);
      if (!(F.velocity_min(k) <= F.velocity_max(k)))
        f.fail_at("velocity_max", fmt::format("axis {}: velocity_max {} is below velocity_min {}", k, F.velocity_max(k),
                                              F.velocity_min(k)));
    }
  }
  if (f.has("blocks")) {
    const auto b = range2(f, "blocks");
    if (b[0] != std::floor(b[0]) || b[1] != std::floor(b[1]) || b[0] < 1 || b[1] > 8)
      f.fail_at("blocks", fmt::format("range [{}, {}] must be whole numbers in [1, 8]", b[0], b[1]));
    F.blocks_lo = static_cast<int>(b[0]);
    F.blocks_hi = static_cast<int>(b[1]);
  }
  return F;
}

DatasetRecipe parse_recipe(const fs::path& path) {
  const toml::table doc = read_toml_file(path);
  DatasetRecipe R;
  R.file = path.string();
  const TomlReader root(doc, R.file, "");
  root.allow_only({"dataset", "fluid", "surface"});
  const TomlReader d = root.sub("dataset");
  d.allow_only({"name", "output", "seed", "frames", "particle_radius", "splits", "container"});
  R.name = d.string("name");
  R.output = d.string("output");
  R.seed = static_cast<std::uint64_t>(d.integer("seed"));
  R.frames = static_cast<int>(d.integer("frames"));
  d.check_range("frames", R.frames, 1, 100000);
  R.radius = d.number_in("particle_radius", 0.025, 1e-3, 0.1);
  const TomlReader sp = d.sub("splits");
  for (const char* s : {"train", "valid", "test"})
    if (sp.has(s)) {
      const int n = static_cast<int>(sp.integer(s));
      sp.check_range(s, n, 0, 1000000);
      R.splits.emplace_back(s, n);
    }
  sp.allow_only({"train", "valid", "test"});
  const TomlReader c = d.sub("container");
  c.allow_only({"min", "max"});
  R.container = {vec3(c, "min"), vec3(c, "max")};

  const TomlReader f = root.sub("fluid");
  const DatasetRecipe::Fluid fluid = parse_fluid(f, DatasetRecipe::Fluid{}, true);
  for (const auto& [split, n] : R.splits)
    R.split_fluid[split] = f.has(split) ? parse_fluid(f.sub(split), fluid, false) : fluid;

  const TomlReader s = root.sub("surface");
  R.kind = s.string("kind");
  if (R.kind != "primitive" && R.kind != "union" && R.kind != "funnel" && R.kind != "files")
    s.fail_at("kind", fmt::format("'{}' is not one of primitive, union, funnel, files", R.kind));
  R.pos_min = vec3(s, "position_min");
  R.pos_max = vec3(s, "position_max");
  R.rotate = s.boolean_or("rotate", true);
  if (R.kind == "files") {
    s.allow_only({"kind", "files", "position_min", "position_max", "rotate", "on_floor"});
    R.on_floor = s.boolean_or("on_floor", false);
    for (const std::string& f : s.strings("files")) {
      try {
        R.files.push_back(sdf::load_surface_file(f));
      } catch (const Error& e) {
        s.fail_at("files", e.what());
      }
      if (R.on_floor && !R.files.back()->bounds().bounded())
        s.fail_at("files", fmt::format("{}: the surface is unbounded, so it cannot stand on the floor", f));
    }
    if (R.files.empty()) s.fail_at("files", "needs at least one surface file");
    return R;
  }
  s.allow_only({"kind", "types", "position_min", "position_max", "rotate", "ranges"});
  R.types = R.kind == "funnel" ? std::vector<std::string>{"funnel"} : s.strings("types");
  if (R.types.empty()) s.fail_at("types", "needs at least one type");
  const TomlReader rg = s.sub("ranges");
  for (const auto& t : R.types) {
    const TomlReader tr = rg.sub(t);
    for (const auto& [k, node] : tr.table()) R.ranges[t].emplace_back(std::string(k.str()), range2(tr, k.str()));
  }
  return R;
}

// A uniform double in [lo, hi] from the raw generator (portable, unlike std distributions).
double uniform(std::mt19937_64& rng, double lo, double hi) {
  const double u = static_cast<double>(rng() >> 11) * 0x1.0p-53;
  return lo + (hi - lo) * u;
}

// One primitive of the recipe's type list, with parameters from its ranges (TOML text, parsed by
// the surface parser so every check of the SDF library applies). Redraws if a constraint fails.
sdf::SdfPtr draw_primitive(const DatasetRecipe& R, std::mt19937_64& rng) {
  for (int attempt = 0; attempt < 100; ++attempt) {
    const std::string& type = R.types[static_cast<std::size_t>(rng() % R.types.size())];
    std::string text = fmt::format("[surface]\ntype = \"{}\"\n", type);
    for (const auto& [key, r] : R.ranges.at(type)) {
      if (type == "box" && key == "size")
        text += fmt::format("size = [{}, {}, {}]\n", uniform(rng, r[0], r[1]), uniform(rng, r[0], r[1]), uniform(rng, r[0], r[1]));
      else
        text += fmt::format("{} = {}\n", key, uniform(rng, r[0], r[1]));
    }
    try {
      const toml::table doc = parse_toml(text, R.file + " (drawn surface)");
      return sdf::parse_surface(TomlReader(doc, R.file, "").sub("surface"));
    } catch (const Error& e) {
      if (attempt == 99) fail("{}: no valid '{}' drawn in 100 tries: {}", R.file, type, e.what());
    }
  }
  return nullptr;
}

// A random rotation: axis uniform on the sphere, angle uniform in [0, 2 pi).
sdf::SdfPtr place(const DatasetRecipe& R, sdf::SdfPtr s, const Eigen::Vector3d& at, std::mt19937_64& rng) {
  Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();
  double angle = 0.0;
  if (R.rotate) {
    const double z = uniform(rng, -1, 1), phi = uniform(rng, 0, 2 * std::numbers::pi);
    axis = {std::sqrt(1 - z * z) * std::cos(phi), std::sqrt(1 - z * z) * std::sin(phi), z};
    angle = uniform(rng, 0, 2 * std::numbers::pi);
  }
  return std::make_shared<sdf::Transform>(std::move(s), at, axis, angle, 1.0);
}

std::uint64_t stream_seed(std::uint64_t seed, const std::string& split, int index) {
  std::uint64_t h = seed * 0x9E3779B97F4A7C15ULL + static_cast<std::uint64_t>(index) + 1;
  for (char c : split) h = (h ^ static_cast<std::uint64_t>(c)) * 0x100000001B3ULL;
  return h;
}

Scene draw(const DatasetRecipe& R, const std::string& split, int index) {
  std::mt19937_64 rng(stream_seed(R.seed, split, index));
  Scene sc;
  sc.container = R.container;
  sc.settings.particle_radius = R.radius;
  sc.seed = static_cast<std::int64_t>(stream_seed(R.seed, split, index) >> 1);
  sc.duration = R.frames * sc.settings.frame_dt;
  Eigen::Vector3d at;
  for (int k = 0; k < 3; ++k) at(k) = uniform(rng, R.pos_min(k), R.pos_max(k));
  sdf::SdfPtr surface;
  if (R.kind == "union") {
    Eigen::Vector3d d(uniform(rng, -0.1, 0.1), uniform(rng, -0.1, 0.1), uniform(rng, -0.05, 0.05));
    sdf::SdfPtr a = place(R, draw_primitive(R, rng), at + d, rng);
    sdf::SdfPtr b = place(R, draw_primitive(R, rng), at - d, rng);
    surface = std::make_shared<sdf::Csg>(sdf::CsgOp::kUnion, std::vector<sdf::SdfPtr>{a, b});
  } else if (R.kind == "funnel") {
    // Funnels stay upright so that the water falls into them.
    surface = std::make_shared<sdf::Transform>(draw_primitive(R, rng), at, Eigen::Vector3d::UnitZ(), 0.0, 1.0);
  } else if (R.kind == "files") {
    // Scene i takes file i mod n; real objects stay upright (rotated about z only), and with
    // on_floor the lowest point of their bounds rests on the container's floor.
    const sdf::SdfPtr& object = R.files[static_cast<std::size_t>(index) % R.files.size()];
    const double angle = R.rotate ? uniform(rng, 0, 2 * std::numbers::pi) : 0.0;
    if (R.on_floor) at.z() = R.container.lo.z() - object->bounds().lo.z();
    surface = std::make_shared<sdf::Transform>(object, at, Eigen::Vector3d::UnitZ(), angle, 1.0);
  } else {
    surface = place(R, draw_primitive(R, rng), at, rng);
  }
  sc.surfaces.push_back(surface);
  const DatasetRecipe::Fluid& F = R.split_fluid.at(split);
  const double margin = 2 * R.radius;
  // One block: the draws of a recipe without the v2 keys are exactly those of earlier versions
  // (size, centre offset, bottom), so old recipes give the same scenes.
  auto draw_block = [&] {
    FluidBlock fb;
    Eigen::Vector3d size;
    for (int k = 0; k < 3; ++k) size(k) = uniform(rng, F.size_min(k), F.size_max(k));
    Eigen::Vector3d centre(at.x() + uniform(rng, -F.offset, F.offset), at.y() + uniform(rng, -F.offset, F.offset), 0.0);
    const double bottom = F.above_surface ? surface->bounds().hi.z() + uniform(rng, F.above_lo, F.above_hi)
                                          : uniform(rng, F.bottom_lo, F.bottom_hi);
    fb.lo = Eigen::Vector3d(centre.x() - size.x() / 2, centre.y() - size.y() / 2, bottom);
    fb.hi = fb.lo + size;
    for (int k = 0; k < 3; ++k) {  // keep the block inside the container
      const double shift = std::max(0.0, R.container.lo(k) + margin - fb.lo(k)) - std::max(0.0, fb.hi(k) - (R.container.hi(k) - margin));
      fb.lo(k) += shift;
      fb.hi(k) += shift;
    }
    if (F.moving)
      for (int k = 0; k < 3; ++k) fb.velocity(k) = uniform(rng, F.velocity_min(k), F.velocity_max(k));
    return fb;
  };
  sc.fluid.push_back(draw_block());
  if (F.blocks_hi > 1) {
    const int count = F.blocks_lo + static_cast<int>(rng() % static_cast<std::uint64_t>(F.blocks_hi - F.blocks_lo + 1));
    // Further blocks may not overlap earlier ones (grown by one particle diameter); a block that
    // finds no free place in 20 draws is left out.
    for (int b = 1; b < count; ++b)
      for (int attempt = 0; attempt < 20; ++attempt) {
        const FluidBlock fb = draw_block();
        const bool free = std::none_of(sc.fluid.begin(), sc.fluid.end(), [&](const FluidBlock& o) {
          return ((fb.lo.array() < o.hi.array() + margin) && (o.lo.array() < fb.hi.array() + margin)).all();
        });
        if (free) {
          sc.fluid.push_back(fb);
          break;
        }
      }
  }
  return sc;
}

struct Moments {  // per-dimension running sums (double, serial)
  Eigen::Vector3d sum = Eigen::Vector3d::Zero(), sum2 = Eigen::Vector3d::Zero();
  double n = 0;
  void add(const Eigen::Vector3d& v) {
    sum += v;
    sum2 += v.cwiseProduct(v);
    n += 1;
  }
  nlohmann::json json() const {
    const Eigen::Vector3d mean = sum / std::max(n, 1.0);
    const Eigen::Vector3d var = (sum2 / std::max(n, 1.0) - mean.cwiseProduct(mean)).cwiseMax(0.0);
    return {{"mean", {mean.x(), mean.y(), mean.z()}}, {"std", {std::sqrt(var.x()), std::sqrt(var.y()), std::sqrt(var.z())}},
            {"count", n}};
  }
};

// Per-split statistics of the scenes, for index.json.
struct SplitStats {
  std::vector<double> particles;
  double speed0_sum = 0, speed0_max = 0, speed_sum = 0, speed_max = 0, speed_count = 0;
  double near = 0, near_count = 0;
};

// Adds scene t to st: its particle count, its mean initial speed (frames 0-1), the speeds (m/s) of
// every 10th frame and the share of particles there within 4r of the surface or a wall.
void add_scene_statistics(const Trajectory& t, SplitStats& st) {
  const int n = t.num_particles(), frames = t.num_frames();
  st.particles.push_back(n);
  if (frames < 2 || n < 1) return;
  const sdf::SdfPtr surface = t.surface();
  const sdf::Container walls(t.container_min, t.container_max);
  const double dt = t.settings.frame_dt, near = 4.0 * t.settings.particle_radius;
  double s0 = 0;
  for (int i = 0; i < n; ++i) s0 += (t.position(1, i) - t.position(0, i)).norm() / dt;
  st.speed0_sum += s0 / n;
  st.speed0_max = std::max(st.speed0_max, s0 / n);
  for (int f = 1; f < frames; f += 10)
    for (int i = 0; i < n; ++i) {
      const Eigen::Vector3d x = t.position(f, i);
      const double v = (x - t.position(f - 1, i)).norm() / dt;
      st.speed_sum += v;
      st.speed_max = std::max(st.speed_max, v);
      st.speed_count += 1;
      const sdf::Vec3<double> q(x.x(), x.y(), x.z());
      double F = walls.eval(q, -1);
      if (surface) F = std::min(F, surface->eval(q, -1));
      st.near += F < near;
      st.near_count += 1;
    }
}

}  // namespace

Scene draw_scene(const fs::path& recipe, const std::string& split, int index) {
  return draw(parse_recipe(recipe), split, index);
}

GenerateSummary generate_dataset(const fs::path& recipe, const GenerateOptions& opt) {
  const DatasetRecipe R = parse_recipe(recipe);
  struct Job {
    std::string split;
    int index;
    fs::path file;
  };
  std::vector<Job> jobs, all;
  for (const auto& [split, n] : R.splits)
    for (int i = 0; i < n; ++i) {
      Job j{split, i, R.output / split / fmt::format("{:05d}.h5", i)};
      if (opt.only_first >= 0 && i >= opt.only_first) continue;
      all.push_back(j);
      if (!fs::exists(j.file)) jobs.push_back(j);
    }
  GenerateSummary sum;
  sum.skipped = static_cast<int>(all.size() - jobs.size());
  // Under MPI (core/cluster.h) every rank lists the missing scenes alike and simulates those it
  // owns (k mod ranks); rank 0 writes the index once all are done. Every rank must see the same
  // output folder (a shared filesystem) and must list the same missing scenes: the check above
  // runs before any rank writes (the barrier below comes after it on every rank).
  cluster::barrier();
  {
    std::vector<Job> mine;
    for (std::size_t k = 0; k < jobs.size(); ++k)
      if (cluster::owns(k)) mine.push_back(jobs[k]);
    jobs.swap(mine);
  }
  if (cluster::is_root())
    fmt::print(stderr, "{}: {} scenes ({} already done), {} frames each, {} at a time{}\n", R.name, all.size(),
               sum.skipped, R.frames, opt.workers,
               cluster::size() > 1 ? fmt::format(" on each of {} MPI ranks", cluster::size()) : "");
  const auto t0 = std::chrono::steady_clock::now();
  std::mutex io_mutex;  // serial HDF5: one file written at a time
  std::atomic<int> done{0}, failed{0};
  Progress progress("generate " + R.name, static_cast<std::int64_t>(jobs.size()));
  std::vector<std::string> errors;
  const int saved_nested = omp_get_max_active_levels();
  omp_set_max_active_levels(1);  // each solver single-threaded inside a worker
#pragma omp parallel for num_threads(opt.workers) schedule(dynamic, 1)
  for (std::size_t j = 0; j < jobs.size(); ++j) {
    try {
      const Scene sc = draw(R, jobs[j].split, jobs[j].index);
      Positions x, v;
      sc.initial_state(x, v);
      Solver solver(sc.settings, sc.container, sc.surfaces, x, v);
      Trajectory t = start_trajectory(sc, solver);
      for (int f = 0; f < R.frames; ++f) {
        const FrameDiagnostics d = solver.step_frame();
        if (d.status != RunStatus::kOk) fail("frame {}: {}", f + 1, to_string(d.status));
        t.append(solver, d);
      }
      std::lock_guard<std::mutex> lock(io_mutex);
      write_trajectory(jobs[j].file, t);
      progress.update(++done);
    } catch (const std::exception& e) {
      std::lock_guard<std::mutex> lock(io_mutex);
      ++failed;
      errors.push_back(fmt::format("{} {}: {}", jobs[j].split, jobs[j].index, e.what()));
    }
  }
  omp_set_max_active_levels(saved_nested);
  progress.finish();
  for (const auto& e : errors) fmt::print(stderr, "failed: {}\n", e);
  sum.generated = static_cast<int>(cluster::sum(done));
  sum.failed = static_cast<int>(cluster::sum(failed));  // also waits for every rank's scenes
  sum.index = R.output / "index.json";
  if (!cluster::is_root()) {
    sum.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return sum;
  }

  // The index: every scene present, and the training statistics.
  nlohmann::json index = {{"name", R.name}, {"recipe", R.file}, {"frames", R.frames}, {"dt", 0.005},
                          {"particle_radius", R.radius}, {"software_version", kVersion}};
  Moments vel, acc;
  std::map<std::string, SplitStats> stats;
  for (const Job& j : all) {
    if (!fs::exists(j.file)) continue;
    const Trajectory t = read_trajectory(j.file);
    index["scenes"][j.split].push_back({{"file", fs::relative(j.file, R.output).string()},
                                        {"particles", t.num_particles()}, {"frames", t.num_frames()}});
    add_scene_statistics(t, stats[j.split]);
    if (j.split != "train") continue;
    for (int f = 1; f < t.num_frames(); ++f)
      for (int i = 0; i < t.num_particles(); ++i) {
        const Eigen::Vector3d v1 = t.position(f, i) - t.position(f - 1, i);
        vel.add(v1);
        if (f >= 2) acc.add(v1 - (t.position(f - 1, i) - t.position(f - 2, i)));
      }
  }
  index["velocity"] = vel.json();
  index["acceleration"] = acc.json();
  for (const auto& [split, st] : stats) {
    std::vector<double> p = st.particles;
    std::sort(p.begin(), p.end());
    double mean = 0;
    for (double v : p) mean += v;
    mean /= std::max<std::size_t>(p.size(), 1);
    index["statistics"][split] = {
        {"scenes", p.size()},
        {"particles", {{"min", p.empty() ? 0 : p.front()}, {"mean", mean}, {"max", p.empty() ? 0 : p.back()}}},
        {"initial_speed", {{"mean", st.speed0_sum / std::max(1.0, 0.0 + p.size())}, {"max", st.speed0_max}}},
        {"speed", {{"mean", st.speed_sum / std::max(1.0, st.speed_count)}, {"max", st.speed_max}}},
        {"near_solid_share", st.near / std::max(1.0, st.near_count)}};
  }
  write_file_atomic(sum.index, index.dump(2) + "\n");
  sum.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return sum;
}

}  // namespace surfsup::sph
