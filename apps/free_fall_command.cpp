// surfsup free-fall --model M.h5 --set DIR:split [--scenes N] [--noise S] [--min-window F]: how a
// model falls (model/free_fall_response.h), per scene of a data set whose truth has a free-fall
// window of at least F frames: one step from the truth's history, the same with the training's
// noise, the part c it takes from the configuration and k from the history, the fixed point
// c / (1 - k) its rollout tends to, its rollout, and how much the step's fall changes per m/s of
// velocity added to the whole block (0 for the truth); in g (the truth: 1); then the one step's
// fall per particle by its number of neighbours within R. The measurement behind
// results/models/README.md ("Why the rollout's fall swings").
#include <cmath>

#include <fmt/format.h>

#include "apps/commands.h"
#include "apps/learned_rollout.h"
#include "apps/training_data.h"
#include "core/error.h"
#include "model/checkpoint.h"
#include "model/free_fall_response.h"
#include "sph/trajectory.h"

namespace surfsup::apps {
namespace fs = std::filesystem;
namespace {

struct Args {
  std::string model, set;
  int scenes = 20, min_window = 10;
  double noise = 1e-4;
};

void run(const Args& a) {
  const model::Model<float> m = model::load_model(a.model);
  const auto colon = a.set.rfind(':');
  if (colon == std::string::npos) fail("--set: '{}' is not DIR:split (e.g. data/primshapes:train)", a.set);
  const DatasetIndex index = read_dataset_index(a.set.substr(0, colon));
  const std::string split = a.set.substr(colon + 1);
  const auto& files = index.split(split);
  const int n = std::min<int>(a.scenes, static_cast<int>(files.size()));
  const bool baseline = m.config().features.mode == model::FeatureMode::kGnsBaseline;
  fmt::print("{} on {} ({} scenes of {}; free-fall windows of at least {} frames; noise {} m per frame), in g:\n\n",
             fs::path(a.model).filename().string(), a.set, n, files.size(), a.min_window, a.noise);
  fmt::print("| scene | window | truth | one step | with noise | configuration c | history k | fixed point c / (1 - k) | rollout | per m/s down | per m/s sideways |\n");
  fmt::print("|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n");
  model::FreeFallResponse sum;
  int counted = 0, stopped = 0;
  for (int s = 0; s < n; ++s) {
    const fs::path file = index.dir / files[static_cast<std::size_t>(s)];
    const sph::Trajectory t = sph::read_trajectory(file);
    check_model_matches(m.config(), t.settings.frame_dt, t.settings.particle_radius, t.container_min, t.container_max,
                        file.string());
    std::vector<model::Positions> frames;
    for (int f = 0; f < t.num_frames(); ++f) frames.push_back(frame_of(t.positions, f));
    const auto surface = t.surface();
    std::optional<model::Positions> particles;
    if (baseline)
      particles = sample_surface_particles(*surface, m.config().features.container_lo, m.config().features.container_hi,
                                           m.config().surface_particles, 1);
    const model::FreeFallResponse r =
        model::free_fall_response(m, frames, surface.get(), particles ? &*particles : nullptr, t.container_min,
                                  t.container_max, t.settings.gravity, a.noise, 7 + static_cast<std::uint64_t>(s),
                                  a.min_window);
    if (r.window == 0) continue;
    fmt::print("| {} | {} | {:.3f} | {:.3f} | {:.3f} | {:.3f} | {:.3f} | {:.2f} | {} | {:+.3f} | {:+.3f} |\n", s, r.window,
               r.truth, r.one_step, r.noisy, r.configuration, r.history(), r.fixed_point(),
               std::isnan(r.rollout) ? std::string("stopped") : fmt::format("{:.3f}", r.rollout), r.velocity_slope_down,
               r.velocity_slope_side);
    ++counted;
    sum.separation += r.separation;
    sum.relative_rms += r.relative_rms;
    for (std::size_t b = 0; b < r.fall_by_neighbours.size(); ++b) {
      sum.fall_by_neighbours[b] += r.fall_by_neighbours[b];
      sum.count_by_neighbours[b] += r.count_by_neighbours[b];
    }
    sum.truth += r.truth;
    sum.one_step += r.one_step;
    sum.noisy += r.noisy;
    sum.configuration += r.configuration;
    sum.velocity_slope_down += r.velocity_slope_down;
    sum.velocity_slope_side += r.velocity_slope_side;
    if (std::isnan(r.rollout)) ++stopped;
    else sum.rollout += r.rollout;
  }
  if (counted == 0) {
    fmt::print("\nno scene of the first {} has a free-fall window of {} frames or more\n", n, a.min_window);
    return;
  }
  const double c = counted;
  model::FreeFallResponse mean{0,
                               sum.truth / c,
                               sum.one_step / c,
                               sum.noisy / c,
                               sum.configuration / c,
                               counted > stopped ? sum.rollout / (counted - stopped) : std::nan(""),
                               sum.velocity_slope_down / c,
                               sum.velocity_slope_side / c};
  fmt::print("| mean of {} | | {:.3f} | {:.3f} | {:.3f} | {:.3f} | {:.3f} | {:.2f} | {:.3f}{} | {:+.3f} | {:+.3f} |\n", counted,
             mean.truth, mean.one_step, mean.noisy, mean.configuration, mean.history(), mean.fixed_point(), mean.rollout,
             stopped ? fmt::format(" ({} stopped)", stopped) : "", mean.velocity_slope_down, mean.velocity_slope_side);
  fmt::print("\nOne step's fall per particle by its neighbours within R (fluid particles at the current frame; the "
             "truth: 1 in every row), over the {} windows:\n\n| neighbours | particle-frames | one step (g) |\n|---:|---:|---:|\n",
             counted);
  for (std::size_t b = 0; b < sum.fall_by_neighbours.size(); ++b)
    if (sum.count_by_neighbours[b] > 0)
      fmt::print("| {}{} | {} | {:.3f} |\n", b, b + 1 == sum.fall_by_neighbours.size() ? "+" : "", sum.count_by_neighbours[b],
                 sum.fall_by_neighbours[b] / sum.count_by_neighbours[b]);
  fmt::print("\nThe one step's relative acceleration of neighbours (pairs within R), the mean of the {} windows' means: "
             "along their separation {:+.3f} g (positive: apart), rms {:.3f} g; the truth: 0 and 0 (a lattice in "
             "translation).\n",
             counted, sum.separation / c, sum.relative_rms / c);
}

}  // namespace

void add_free_fall_command(CLI::App& app) {
  auto a = std::make_shared<Args>();
  CLI::App* cmd = app.add_subcommand(
      "free-fall", "How a model falls: one step, the parts from configuration and history, the rollout's fixed point");
  cmd->add_option("--model", a->model, "model checkpoint (HDF5)")->required()->check(CLI::ExistingFile);
  cmd->add_option("--set", a->set, "DIR:split, e.g. data/primshapes:train")->required();
  cmd->add_option("--scenes", a->scenes, "the first N scenes of the split")->capture_default_str()->check(CLI::Range(1, 1000000));
  cmd->add_option("--noise", a->noise, "random-walk noise of the 'with noise' column (m per frame)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 1.0));
  cmd->add_option("--min-window", a->min_window, "scenes whose free-fall window is shorter are left out (frames)")
      ->capture_default_str()
      ->check(CLI::Range(2, 100000));
  cmd->callback([a] { run(*a); });
}

}  // namespace surfsup::apps
