// surfsup evaluate --models A.h5,B.h5 --sets DIR:split,... [--scenes N] [--steps N] [--projection]
// [--surface-particles 500,2000,fluid] [-o results/eval/table1]: learned rollouts of every test scene with every model, compared with
// the SPH ground truth (model/metrics.h), tabulated as Table 1 of SURFSUP: one row per test set,
// one column group per model (and, with --projection, a column for each SURFSUP model with the
// zero-penetration projection). Writes <output>.md and <output>.json.
//
// Per set and model: mean Chamfer (mean over scenes of each rollout's mean over frames), Chamfer
// surface (mean over scenes of each rollout's sum over frames), inside (mean over scenes of the
// particle-frames with F < 0), mean F inside (over all inside particle-frames of the set),
// free flight (model/free_flight.h: the acceleration of predicted particles that touch nothing,
// against g, over all such particle-frames of the set, with the ground truth's beside it), the
// free-fall window (model/free_fall_window.h: the centre of mass's acceleration and the mean
// Chamfer while the truth touches nothing, over the scenes that have such a window),
// diverged (rollouts that ended early: a non-finite coordinate or a particle out of the
// container), the mean wall time per step and graph size (and its largest step's edges).
// --surface-particles replaces each GNS baseline's column by one per count of surface particles
// sampled on the scene's surface ("fluid": as many as the scene has fluid particles, the paper's
// ratio), for the paper's surface-particle study (its Fig. 7); it also writes
// <output>.surface_particles.png (inside, Chamfer surface per counted frame and largest graph
// against the count, SURFSUP's columns as flat lines). The JSON also holds every rollout's
// own metrics and status ("per_scene", in scene order). Rollouts run two at a time, one per
// core (each single-threaded), so the step times are comparable between models of one run.
// By horizon (frames 1-50, 51-100, 101-200, 201-end of each rollout): mean Chamfer and Chamfer
// surface per counted frame, pooled over the set's rollouts, to tell an error near the surface
// in the first contact from one grown over a long rollout.
#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <functional>
#include <map>
#include <mutex>

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <omp.h>

#include "apps/commands.h"
#include "apps/learned_rollout.h"
#include "apps/training_data.h"
#include "core/atomic_path.h"
#include "core/error.h"
#include "core/progress.h"
#include "io/draw.h"
#include "io/plot.h"
#include "io/png.h"
#include "model/checkpoint.h"

namespace surfsup::apps {
namespace fs = std::filesystem;
namespace {

struct Args {
  std::string models, sets, output = "results/eval/table1";
  std::string surface_particles;  // comma-separated counts or "fluid"; empty: each baseline's own
  int scenes = -1, steps = -1;
  bool projection = false;
};

struct Column {
  std::string name;
  const model::Model<float>* model;
  bool project;
  int surface_particles = 0;  // > 0: the baseline samples this many surface particles instead of its own count
  bool per_fluid = false;     // the baseline samples as many surface particles as the scene has fluid particles
  bool resampled() const { return surface_particles > 0 || per_fluid; }  // a --surface-particles column
};

// A --surface-particles entry: a count (> 0) or "fluid" (-1).
int parse_surface_particles(const std::string& item) {
  if (item == "fluid") return -1;
  std::size_t used = 0;
  long v = 0;
  try {
    v = std::stol(item, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != item.size() || v < 1 || v > 100000000)
    fail("--surface-particles: '{}' is neither a count from 1 to 1e8 nor 'fluid'", item);
  return static_cast<int>(v);
}

// Horizon windows of a rollout's frames, 1-based and inclusive; the last runs to the end.
constexpr std::array<std::pair<int, int>, 4> kHorizons{{{1, 50}, {51, 100}, {101, 200}, {201, 1 << 30}}};

std::string horizon_label(const std::pair<int, int>& h) {
  return h.second >= (1 << 30) ? fmt::format("{}-end", h.first) : fmt::format("{}-{}", h.first, h.second);
}

struct Horizon {
  double frames = 0, chamfer = 0;          // frames and Chamfer (m) summed over the rollouts
  double surface_frames = 0, surface = 0;  // frames Chamfer surface counts, and its sum (m)
};

// Sums over the rollouts of a set that have a free-fall window (apps/learned_rollout.h).
struct FreeFall {
  int scenes = 0;
  double accel = 0, accel_error_sq = 0, truth_accel = 0;  // in g; (a - 1)^2
  double frames = 0, chamfer = 0;                         // predicted frames in the windows, Chamfer summed (m)
};

struct Cell {
  int scenes = 0, diverged = 0;
  double chamfer = 0, chamfer_surface = 0, inside = 0, f_inside_sum = 0;
  double surface_missed = 0, surface_extra = 0;  // frames, summed over the rollouts
  double surface_frames = 0;  // frames Chamfer surface counts (both clouds near it), summed
  std::int64_t inside_count = 0;
  std::array<Horizon, kHorizons.size()> horizons;
  model::FreeFlightStats free_flight;  // pooled over the set's rollouts
  FreeFall free_fall;                  // over the scenes with a free-fall window
  double step_seconds = 0, nodes = 0, edges = 0;
  std::int64_t max_edges = 0;  // of any step of any rollout
  std::vector<std::string> failures;
  std::map<int, nlohmann::json> per_scene;  // scene index -> that rollout's metrics
  // Rollouts that ran to the trajectory's end: scene index -> (Chamfer surface, inside).
  std::map<int, std::pair<double, double>> complete;
  // Over the scenes that every column of the set ran to the end (set after all rollouts).
  int common_scenes = 0;
  double common_chamfer_surface = 0, common_inside = 0;
};

// Fills each cell's common_* fields: the sums of a set's cells over the scenes complete in all.
void pool_common_scenes(std::vector<Cell>& row) {
  if (row.empty()) return;
  for (const auto& entry : row[0].complete) {
    const int scene = entry.first;
    if (!std::all_of(row.begin(), row.end(), [&](const Cell& c) { return c.complete.count(scene) > 0; })) continue;
    for (Cell& c : row) {
      const auto& [surface, inside] = c.complete.at(scene);
      ++c.common_scenes;
      c.common_chamfer_surface += surface;
      c.common_inside += inside;
    }
  }
}

nlohmann::json free_flight_json(const model::FreeFlightStats& s) {
  return {{"samples", s.samples}, {"along_g", s.along_g}, {"rms_error", s.rms_error}};
}

// "along_g (rms_error)", or "-" without samples.
std::string free_flight_text(const model::FreeFlightStats& s) {
  return s.samples > 0 ? fmt::format("{:.3f} ({:.3f})", s.along_g, s.rms_error) : std::string("-");
}

std::vector<std::string> split_list(const std::string& s) {
  std::vector<std::string> out;
  std::size_t start = 0;
  while (start <= s.size()) {
    const std::size_t end = s.find(',', start);
    const std::string item = s.substr(start, end == std::string::npos ? std::string::npos : end - start);
    if (!item.empty()) out.push_back(item);
    if (end == std::string::npos) break;
    start = end + 1;
  }
  return out;
}

// The surface-particle study (--surface-particles): per set a row of three panels (particles
// inside per rollout, Chamfer surface per counted frame, the largest step's edges) against the
// baseline's surface-particle count; a "fluid" column sits at the set's mean fluid particle count;
// every other column is a flat line across the counts.
io::Image surface_particle_study(const std::vector<Column>& cols, const std::vector<std::vector<Cell>>& table,
                                 const std::vector<double>& mean_fluid,
                                 const std::function<std::string(std::size_t)>& set_label) {
  struct Panel {
    std::string title, y_label;
    std::function<double(const Cell&)> value;
  };
  const std::vector<Panel> panels{
      {"particles inside", "particle-frames per rollout",
       [](const Cell& c) { return c.inside / std::max(1, c.scenes); }},
      {"Chamfer surface per frame", "cm",
       [](const Cell& c) { return c.surface_frames > 0 ? 100 * c.chamfer_surface / c.surface_frames : 0.0; }},
      {"largest graph", "edges", [](const Cell& c) { return static_cast<double>(c.max_edges); }}};
  const std::array<io::Rgb, 6> colours{{{31, 119, 180}, {214, 39, 40}, {44, 160, 44}, {148, 103, 189}, {255, 127, 14},
                                        {23, 190, 207}}};
  std::vector<io::Image> tiles;
  for (std::size_t si = 0; si < table.size(); ++si) {
    for (const Panel& panel : panels) {
      // x of a column: its count; the baselines' points joined per model, the others flat lines.
      const auto x_of = [&](const Column& c) { return c.per_fluid ? mean_fluid[si] : static_cast<double>(c.surface_particles); };
      double lo = 1e300, hi = -1e300;
      for (const Column& c : cols)
        if (c.resampled()) {
          lo = std::min(lo, x_of(c));
          hi = std::max(hi, x_of(c));
        }
      // Per baseline model: its label and (count, value) points.
      std::map<const model::Model<float>*, std::pair<std::string, std::vector<std::pair<double, double>>>> baselines;
      std::vector<io::PlotSeries> series;
      for (std::size_t c = 0; c < cols.size(); ++c) {
        const double v = panel.value(table[si][c]);
        if (cols[c].resampled()) {
          auto& [label, points] = baselines[cols[c].model];
          label = cols[c].name.substr(0, cols[c].name.find(" ("));
          points.emplace_back(x_of(cols[c]), v);
        } else {
          series.push_back({cols[c].name, {lo, hi}, {v, v}});
        }
      }
      for (auto& [model, entry] : baselines) {
        auto& [label, points] = entry;
        std::sort(points.begin(), points.end());  // in count order, so the line joins neighbours
        io::PlotSeries b{label, {}, {}};
        b.markers = true;
        for (const auto& [x, y] : points) {
          b.x.push_back(x);
          b.y.push_back(y);
        }
        series.push_back(std::move(b));
      }
      for (std::size_t k = 0; k < series.size(); ++k) series[k].color = colours[k % colours.size()];
      io::PlotOptions po;
      po.width = 600;
      po.height = 360;
      po.title = fmt::format("{}: {}", set_label(si), panel.title);
      po.x_label = "baseline's surface particles";
      po.y_label = panel.y_label;
      tiles.push_back(io::line_plot(series, po));
    }
  }
  return io::draw::tile(tiles, static_cast<int>(panels.size()));
}

void run(const Args& a) {
  const auto model_files = split_list(a.models);
  const auto set_specs = split_list(a.sets);
  if (model_files.empty()) fail("--models: no model given");
  if (set_specs.empty()) fail("--sets: no test set given");
  std::vector<std::unique_ptr<model::Model<float>>> models;
  std::vector<Column> cols;
  std::vector<int> counts;
  for (const auto& item : split_list(a.surface_particles)) counts.push_back(parse_surface_particles(item));
  for (const auto& f : model_files) {
    models.push_back(std::make_unique<model::Model<float>>(model::load_model(f)));
    const std::string stem = fs::path(f).stem().string();
    if (counts.empty() || models.back()->config().features.mode != model::FeatureMode::kGnsBaseline) {
      cols.push_back({stem, models.back().get(), false});
      continue;
    }
    for (const int k : counts)
      cols.push_back({k < 0 ? stem + " (as many surface particles as fluid)" : fmt::format("{} ({} surface particles)", stem, k),
                      models.back().get(), false, std::max(k, 0), k < 0});
  }
  if (!counts.empty() && std::none_of(models.begin(), models.end(), [](const auto& m) {
        return m->config().features.mode == model::FeatureMode::kGnsBaseline;
      }))
    fail("--surface-particles: none of --models is a GNS baseline (the counts are the baseline's surface particles)");
  if (a.projection)
    for (std::size_t i = 0; i < model_files.size(); ++i)
      if (models[i]->config().features.mode == model::FeatureMode::kSurfsup)
        cols.push_back({fs::path(model_files[i]).stem().string() + " + projection", models[i].get(), true});

  struct Set {
    std::string label;
    DatasetIndex index;
    std::string split;
  };
  std::vector<Set> sets;
  for (const auto& spec : set_specs) {
    const auto colon = spec.rfind(':');
    if (colon == std::string::npos) fail("--sets: '{}' is not DIR:split (e.g. data/prim_ood:test)", spec);
    Set s{spec, read_dataset_index(spec.substr(0, colon)), spec.substr(colon + 1)};
    s.label = s.index.name;
    (void)s.index.split(s.split);  // Error for an unknown split
    sets.push_back(std::move(s));
  }

  std::vector<std::vector<Cell>> table(sets.size(), std::vector<Cell>(cols.size()));
  // The ground truth's free flight over the frames compared, per set (from the first column's rollouts).
  std::vector<model::FreeFlightStats> truth_free(sets.size());
  std::vector<double> fluid_particles(sets.size(), 0.0);  // summed over the set's scenes (first column's jobs)
  const int saved_levels = omp_get_max_active_levels();
  omp_set_max_active_levels(1);
  for (std::size_t si = 0; si < sets.size(); ++si) {
    const Set& set = sets[si];
    const auto& files = set.index.split(set.split);
    const int n = a.scenes < 0 ? static_cast<int>(files.size()) : std::min<int>(a.scenes, static_cast<int>(files.size()));
    std::vector<std::pair<int, std::size_t>> jobs;  // (scene, column)
    for (int i = 0; i < n; ++i)
      for (std::size_t c = 0; c < cols.size(); ++c) jobs.emplace_back(i, c);
    Progress progress(fmt::format("evaluate {}", set.label), static_cast<std::int64_t>(jobs.size()));
    std::mutex mutex;
    std::atomic<int> done{0};
    std::exception_ptr error;
#pragma omp parallel for schedule(dynamic, 1) num_threads(2)
    for (std::size_t j = 0; j < jobs.size(); ++j) {
      try {
        const auto [scene, c] = jobs[j];
        const fs::path file = set.index.dir / files[static_cast<std::size_t>(scene)];
        const sph::Trajectory truth = sph::read_trajectory(file);
        const Column& col = cols[c];
        check_model_matches(col.model->config(), truth.settings.frame_dt, truth.settings.particle_radius,
                            truth.container_min, truth.container_max, file.string());
        std::optional<model::Model<float>> resampled;  // the baseline with another surface sample size
        if (col.resampled()) {
          const auto& fc = col.model->config().features;
          resampled = hosted_in_container(*col.model, fc.container_lo, fc.container_hi,
                                          col.per_fluid ? static_cast<int>(truth.positions.dims[1]) : col.surface_particles);
        }
        model::RolloutOptions opt;
        opt.simulator.project = col.project;
        const LearnedRollout r = rollout_from_trajectory(resampled ? *resampled : *col.model, truth, a.steps, opt);
        std::lock_guard lock(mutex);
        Cell& cell = table[si][c];
        ++cell.scenes;
        if (!r.result.status.ok()) {
          ++cell.diverged;
          cell.failures.push_back(fmt::format("{}: {}", file.string(), r.result.status.describe()));
        }
        if (r.metrics) {
          cell.chamfer += r.metrics->mean_chamfer;
          cell.chamfer_surface += r.metrics->chamfer_surface;
          cell.inside += static_cast<double>(r.metrics->inside);
          cell.inside_count += r.metrics->inside;
          cell.surface_missed += r.metrics->surface_missed;
          cell.surface_extra += r.metrics->surface_extra;
          cell.surface_frames += r.metrics->frames - r.metrics->chamfer_surface_empty;
          cell.f_inside_sum += r.metrics->mean_f_inside * static_cast<double>(r.metrics->inside);
          for (std::size_t k = 0; k < r.metrics->chamfer_by_frame.size(); ++k) {
            const int frame = static_cast<int>(k) + 1;
            std::size_t w = 0;
            while (frame > kHorizons[w].second) ++w;
            Horizon& h = cell.horizons[w];
            ++h.frames;
            h.chamfer += r.metrics->chamfer_by_frame[k];
            if (!std::isnan(r.metrics->chamfer_surface_by_frame[k])) {
              ++h.surface_frames;
              h.surface += r.metrics->chamfer_surface_by_frame[k];
            }
          }
          if (r.result.status.ok())
            cell.complete[scene] = {r.metrics->chamfer_surface, static_cast<double>(r.metrics->inside)};
        }
        if (c == 0 && r.truth_free_flight) truth_free[si] = model::pool(truth_free[si], *r.truth_free_flight);
        if (c == 0) fluid_particles[si] += static_cast<double>(truth.positions.dims[1]);
        const auto& ff = r.free_flight;
        cell.free_flight = model::pool(cell.free_flight, ff);
        if (r.free_fall) {
          FreeFall& w = cell.free_fall;
          ++w.scenes;
          w.accel += r.free_fall->predicted_accel;
          w.accel_error_sq += (r.free_fall->predicted_accel - 1) * (r.free_fall->predicted_accel - 1);
          w.truth_accel += r.free_fall->truth_accel;
          w.frames += r.free_fall->last;
          w.chamfer += r.free_fall->mean_chamfer * r.free_fall->last;
        }
        cell.step_seconds += r.mean_step_seconds;
        cell.nodes += r.mean_nodes;
        cell.edges += r.mean_edges;
        cell.max_edges = std::max(cell.max_edges, r.max_edges);
        nlohmann::json& one = cell.per_scene[scene];
        one = {{"file", files[static_cast<std::size_t>(scene)]},
               {"status", r.result.status.describe()},
               {"steps", r.result.steps_run()},
               {"ms_per_step", 1e3 * r.mean_step_seconds},
               {"nodes", r.mean_nodes},
               {"edges", r.mean_edges},
               {"max_edges", r.max_edges},
               {"free_flight", free_flight_json(ff)}};
        if (r.free_fall)
          one["free_fall_window"] = {{"last_frame", r.free_fall->last},
                                     {"accel_g", r.free_fall->predicted_accel},
                                     {"truth_accel_g", r.free_fall->truth_accel},
                                     {"mean_chamfer", r.free_fall->mean_chamfer}};
        if (r.metrics) {
          one["mean_chamfer"] = r.metrics->mean_chamfer;
          one["chamfer_surface"] = r.metrics->chamfer_surface;
          one["chamfer_surface_empty_frames"] = r.metrics->chamfer_surface_empty;
          one["frames"] = r.metrics->frames;
          one["surface_missed_frames"] = r.metrics->surface_missed;
          one["surface_extra_frames"] = r.metrics->surface_extra;
          one["inside"] = r.metrics->inside;
          one["mean_f_inside"] = r.metrics->mean_f_inside;
        }
      } catch (...) {
        std::lock_guard lock(mutex);
        if (!error) error = std::current_exception();
      }
      const int d = ++done;
      if (omp_get_thread_num() == 0) progress.update(d);
    }
    progress.finish();
    if (error) {
      omp_set_max_active_levels(saved_levels);
      std::rethrow_exception(error);
    }
  }
  omp_set_max_active_levels(saved_levels);
  for (auto& row : table) pool_common_scenes(row);

  // Tables.
  nlohmann::json json;
  json["models"] = model_files;
  json["steps"] = a.steps;
  json["scenes_per_set"] = a.scenes;
  std::string md = "# Table 1: learned rollouts against the SPH ground truth\n\n";
  md += fmt::format("Command: `surfsup evaluate --models {} --sets {}{}{}{}{}`\n\n", a.models, a.sets,
                    a.scenes >= 0 ? fmt::format(" --scenes {}", a.scenes) : "",
                    a.steps >= 0 ? fmt::format(" --steps {}", a.steps) : "",
                    a.projection ? " --projection" : "",
                    a.surface_particles.empty() ? "" : " --surface-particles " + a.surface_particles);
  md += "Every metric is per rollout, averaged over the scenes of a set (model/metrics.h): Chamfer surface "
        "restricts both clouds to particles with F < R; inside counts predicted particles with F < 0 over all "
        "frames. Rollouts start from each trajectory's first 6 frames and run to its end; two run at a time, one "
        "per core, so step times compare between columns of one run.\n\n";
  struct Metric {
    std::string title;
    std::function<std::string(const Cell&)> value;
    std::string note = {};  // printed under the table when not empty
  };
  // "<head> set1 value1; set2 value2." with value(si) per set.
  auto per_set_note = [&](std::string note, const std::function<std::string(std::size_t)>& value) {
    for (std::size_t si = 0; si < sets.size(); ++si)
      note += fmt::format(" {} {}{}", sets[si].label, value(si), si + 1 < sets.size() ? ";" : ".");
    return note;
  };
  const std::string truth_note = per_set_note("The SPH ground truth over the same frames (first column's rollout lengths):",
                                              [&](std::size_t si) { return free_flight_text(truth_free[si]); });
  auto per_scene = [](const Cell& c, double v) { return v / std::max(1, c.scenes); };
  // A rollout that stops early sums fewer frames; these rows compare the columns on equal rollouts.
  const std::string common_note = per_set_note("Scenes that every column ran to the trajectory's end:", [&](std::size_t si) {
    return table[si].empty() ? std::string("0 of 0") : fmt::format("{} of {}", table[si][0].common_scenes, table[si][0].scenes);
  });
  auto per_common = [](const Cell& c, double v) { return c.common_scenes > 0 ? v / c.common_scenes : 0.0; };
  auto horizon_title = [](const std::string& head) {
    std::string t = head + "; frames";
    for (std::size_t w = 0; w < kHorizons.size(); ++w) t += (w ? " / " : " ") + horizon_label(kHorizons[w]);
    return t + ")";
  };
  // "a / b / c / d", one value per window (negative: "-").
  auto horizon_text = [](const Cell& c, const std::function<double(const Horizon&)>& value) {
    std::string t;
    for (std::size_t w = 0; w < kHorizons.size(); ++w) {
      const double v = value(c.horizons[w]);
      t += (w ? " / " : "") + (v < 0 ? std::string("-") : fmt::format("{:.2f}", v));
    }
    return t;
  };
  const std::vector<Metric> metrics{
      {"Mean Chamfer distance (m)", [&](const Cell& c) { return fmt::format("{:.4e}", per_scene(c, c.chamfer)); }},
      {"Chamfer surface (m, summed over frames)",
       [&](const Cell& c) { return fmt::format("{:.4e}", per_scene(c, c.chamfer_surface)); }},
      {"Particles inside the surface (particle-frames per rollout)",
       [&](const Cell& c) { return fmt::format("{:.1f}", per_scene(c, c.inside)); }},
      {"Frames where only one cloud is near the surface, per rollout: only the truth / only the prediction",
       [&](const Cell& c) {
         return fmt::format("{:.1f} / {:.1f}", per_scene(c, c.surface_missed), per_scene(c, c.surface_extra));
       },
       "Chamfer surface adds 0 for such a frame, though the prediction is wrong there near the surface."},
      {"Chamfer surface per frame it counts (cm; frames where both clouds are near the surface)",
       [&](const Cell& c) {
         return fmt::format("{:.2f}", c.surface_frames > 0 ? 100 * c.chamfer_surface / c.surface_frames : 0.0);
       },
       "Chamfer surface (summed over frames) divided by the frames it adds: a model whose water leaves the "
       "surface early sums fewer frames, so this compares accuracy near the surface."},
      {horizon_title("Mean Chamfer by horizon (cm per frame"),
       [&](const Cell& c) {
         return horizon_text(c, [](const Horizon& h) { return h.frames > 0 ? 100 * h.chamfer / h.frames : -1.0; });
       }},
      {horizon_title("Chamfer surface per frame it counts, by horizon (cm"),
       [&](const Cell& c) {
         return horizon_text(
             c, [](const Horizon& h) { return h.surface_frames > 0 ? 100 * h.surface / h.surface_frames : -1.0; });
       },
       "Frames are numbered from the first predicted one; '-' where no rollout reached the window or no "
       "frame of it had both clouds near the surface."},
      {"Chamfer surface on the scenes every column ran to the end (m, summed over frames)",
       [&](const Cell& c) { return fmt::format("{:.4e}", per_common(c, c.common_chamfer_surface)); }, common_note},
      {"Particles inside on the scenes every column ran to the end (particle-frames per rollout)",
       [&](const Cell& c) { return fmt::format("{:.1f}", per_common(c, c.common_inside)); }, common_note},
      {"Mean F of inside particles (m)",
       [&](const Cell& c) {
         return fmt::format("{:.3e}", c.inside_count > 0 ? c.f_inside_sum / static_cast<double>(c.inside_count) : 0.0);
       }},
      {"Free flight: acceleration along g of particles touching nothing, in g (rms error)",
       [&](const Cell& c) { return free_flight_text(c.free_flight); }, truth_note},
      {fmt::format("Free-fall window: centre-of-mass acceleration in g (rms of a - 1 over the scenes) / mean Chamfer (cm) / "
                   "scenes with a window of at least {} frames",
                   kMinFreeFallFrames),
       [&](const Cell& c) {
         const FreeFall& w = c.free_fall;
         if (w.scenes == 0) return std::string("-");
         return fmt::format("{:.3f} ({:.3f}) / {:.2f} / {}", w.accel / w.scenes, std::sqrt(w.accel_error_sq / w.scenes),
                            w.frames > 0 ? 100 * w.chamfer / w.frames : 0.0, w.scenes);
       },
       "The window of a scene runs from the last given frame until the ground truth first has a particle within R of "
       "the surface or a wall (model/free_fall_window.h): nothing outside the water acts on it, so its centre of mass "
       "falls at g; the acceleration is a least-squares parabola through the centre of mass over the window. The "
       "ground truth's own (first column's scenes):" +
           [&] {
             std::string t;
             for (std::size_t si = 0; si < sets.size(); ++si) {
               const FreeFall& w = table[si].empty() ? FreeFall{} : table[si][0].free_fall;
               t += fmt::format(" {} {}{}", sets[si].label, w.scenes ? fmt::format("{:.4f} g", w.truth_accel / w.scenes) : "-",
                                si + 1 < sets.size() ? ";" : ".");
             }
             return t;
           }()},
      {"Diverged rollouts (of scenes)", [&](const Cell& c) { return fmt::format("{} / {}", c.diverged, c.scenes); }},
      {"Wall time per step (ms)", [&](const Cell& c) { return fmt::format("{:.2f}", 1e3 * per_scene(c, c.step_seconds)); }},
      {"Graph nodes per step", [&](const Cell& c) { return fmt::format("{:.0f}", per_scene(c, c.nodes)); }},
      {"Graph edges per step", [&](const Cell& c) { return fmt::format("{:.0f}", per_scene(c, c.edges)); }},
      {"Graph edges of the largest step (of any rollout)", [&](const Cell& c) { return fmt::format("{}", c.max_edges); }},
  };
  for (const Metric& metric : metrics) {
    md += fmt::format("## {}\n\n| set | scenes |", metric.title);
    std::string rule = "|---|---:|";
    for (const auto& c : cols) {
      md += fmt::format(" {} |", c.name);
      rule += "---:|";
    }
    md += "\n" + rule + "\n";
    for (std::size_t si = 0; si < sets.size(); ++si) {
      md += fmt::format("| {} ({}) | {} |", sets[si].label, sets[si].split, table[si].empty() ? 0 : table[si][0].scenes);
      for (std::size_t c = 0; c < cols.size(); ++c) md += fmt::format(" {} |", metric.value(table[si][c]));
      md += "\n";
    }
    if (!metric.note.empty()) md += "\n" + metric.note + "\n";
    md += "\n";
  }
  for (std::size_t si = 0; si < sets.size(); ++si) {
    nlohmann::json row;
    row["set"] = sets[si].label;
    row["split"] = sets[si].split;
    row["truth_free_flight"] = free_flight_json(truth_free[si]);
    row["scenes_complete_in_every_column"] = table[si].empty() ? 0 : table[si][0].common_scenes;
    for (std::size_t c = 0; c < cols.size(); ++c) {
      Cell& cell = table[si][c];
      std::sort(cell.failures.begin(), cell.failures.end());
      nlohmann::json scenes = nlohmann::json::array();
      for (const auto& [index, one] : cell.per_scene) scenes.push_back(one);
      const double k = std::max(1, cell.scenes);
      const double f_inside = cell.inside_count > 0 ? cell.f_inside_sum / static_cast<double>(cell.inside_count) : 0.0;
      nlohmann::json horizons = nlohmann::json::array();
      for (std::size_t w = 0; w < kHorizons.size(); ++w) {
        const Horizon& h = cell.horizons[w];
        horizons.push_back({{"first_frame", kHorizons[w].first},
                            {"last_frame", kHorizons[w].second >= (1 << 30) ? -1 : kHorizons[w].second},
                            {"frames", h.frames / k},
                            {"mean_chamfer", h.frames > 0 ? h.chamfer / h.frames : 0.0},
                            {"chamfer_surface_frames", h.surface_frames / k},
                            {"chamfer_surface_per_frame", h.surface_frames > 0 ? h.surface / h.surface_frames : 0.0}});
      }
      row["columns"][cols[c].name] = {{"scenes", cell.scenes},
                                      {"mean_chamfer", cell.chamfer / k},
                                      {"chamfer_surface", cell.chamfer_surface / k},
                                      {"inside", cell.inside / k},
                                      {"surface_missed_frames", cell.surface_missed / k},
                                      {"surface_extra_frames", cell.surface_extra / k},
                                      {"chamfer_surface_per_frame",
                                       cell.surface_frames > 0 ? cell.chamfer_surface / cell.surface_frames : 0.0},
                                      {"chamfer_surface_common", per_common(cell, cell.common_chamfer_surface)},
                                      {"inside_common", per_common(cell, cell.common_inside)},
                                      {"mean_f_inside", f_inside},
                                      {"diverged", cell.diverged},
                                      {"failures", cell.failures},
                                      {"ms_per_step", 1e3 * cell.step_seconds / k},
                                      {"nodes", cell.nodes / k},
                                      {"edges", cell.edges / k},
                                      {"max_edges", cell.max_edges},
                                      {"free_flight", free_flight_json(cell.free_flight)},
                                      {"free_fall_window",
                                       {{"scenes", cell.free_fall.scenes},
                                        {"accel_g", cell.free_fall.scenes ? cell.free_fall.accel / cell.free_fall.scenes : 0.0},
                                        {"accel_rms_error", cell.free_fall.scenes ? std::sqrt(cell.free_fall.accel_error_sq / cell.free_fall.scenes) : 0.0},
                                        {"truth_accel_g", cell.free_fall.scenes ? cell.free_fall.truth_accel / cell.free_fall.scenes : 0.0},
                                        {"mean_chamfer", cell.free_fall.frames > 0 ? cell.free_fall.chamfer / cell.free_fall.frames : 0.0}}},
                                      {"by_horizon", horizons},
                                      {"per_scene", scenes}};
    }
    json["rows"].push_back(row);
  }
  const fs::path out(a.output);
  if (!out.parent_path().empty()) fs::create_directories(out.parent_path());
  write_file_atomic(fs::path(a.output + ".md"), md);
  write_file_atomic(fs::path(a.output + ".json"), json.dump(2) + "\n");
  fmt::print("{}", md);
  std::string pictures;
  if (!counts.empty()) {
    std::vector<double> mean_fluid(sets.size());
    for (std::size_t si = 0; si < sets.size(); ++si)
      mean_fluid[si] = fluid_particles[si] / std::max(1, table[si].empty() ? 0 : table[si][0].scenes);
    const fs::path png(a.output + ".surface_particles.png");
    io::write_png(png, surface_particle_study(cols, table, mean_fluid, [&](std::size_t si) {
                    return sets[si].label;
                  }));
    pictures = ", " + png.string();
  }
  fmt::print("written: {}.md, {}.json{}\n", a.output, a.output, pictures);
}

}  // namespace

void add_evaluate_command(CLI::App& app) {
  auto a = std::make_shared<Args>();
  CLI::App* cmd = app.add_subcommand("evaluate", "Roll models out on test sets and tabulate the metrics (Table 1)");
  cmd->add_option("--models", a->models, "comma-separated model checkpoints")->required();
  cmd->add_option("--sets", a->sets, "comma-separated DIR:split test sets (e.g. data/prim_ood:test)")->required();
  cmd->add_option("--scenes", a->scenes, "only the first N scenes of each set")->check(CLI::Range(1, 1000000));
  cmd->add_option("--steps", a->steps, "steps per rollout (default: to each trajectory's end)")->check(CLI::Range(1, 1000000));
  cmd->add_flag("--projection", a->projection, "add a column per SURFSUP model with the zero-penetration projection");
  cmd->add_option("--surface-particles", a->surface_particles,
                  "comma-separated surface-particle counts for each GNS baseline, 'fluid' for as many as the scene's "
                  "fluid particles (one column each; writes <output>.surface_particles.png)");
  cmd->add_option("-o,--output", a->output, "output path without extension (default results/eval/table1)");
  cmd->callback([a] { run(*a); });
}

}  // namespace surfsup::apps
