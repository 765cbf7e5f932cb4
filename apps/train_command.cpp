// surfsup train <recipe.toml> [--resume] [--steps N]: train a learned simulator (model/training.h)
// on a generated dataset, with checkpoints, validation, progress and training curves.
//
// The recipe's keys: apps/training_recipe.h.
//
// Without --resume an existing checkpoint is an error (nothing is overwritten); with it, the run
// continues from the checkpoint's step with its optimiser and sampler state, bit for bit as if it
// had not stopped. Ctrl-C (SIGINT) or SIGTERM saves a checkpoint before exiting.
#include <csignal>
#include <atomic>
#include <chrono>
#include <cmath>

#include <fmt/format.h>

#include "apps/commands.h"
#include "apps/training_data.h"
#include "apps/training_recipe.h"
#include "core/atomic_path.h"
#include "core/cluster.h"
#include "core/error.h"
#include "core/progress.h"
#include "core/resources.h"
#include "core/toml_reader.h"
#include "io/plot.h"
#include "io/png.h"
#include "model/checkpoint.h"
#include "model/training.h"
#include "sph/trajectory.h"

namespace surfsup::apps {
namespace fs = std::filesystem;
namespace {

std::atomic<bool> g_stop{false};
extern "C" void on_stop_signal(int) { g_stop = true; }

// Whether two configs describe the same network and inputs. The normalisation is left out: a
// resumed run keeps its checkpoint's, even if the dataset has grown since.
bool same_structure(const model::ModelConfig& a, const model::ModelConfig& b) {
  const auto& fa = a.features;
  const auto& fb = b.features;
  return fa.mode == fb.mode && fa.radius == fb.radius && fa.num_velocities == fb.num_velocities &&
         fa.wall_features == fb.wall_features && fa.sdf_gradient_taper == fb.sdf_gradient_taper && fa.smooth_clip == fb.smooth_clip &&
         fa.history_accelerations == fb.history_accelerations && fa.relative_velocities == fb.relative_velocities &&
         fa.container_lo == fb.container_lo && a.gnn.edge_in == b.gnn.edge_in &&
         fa.container_hi == fb.container_hi && a.gnn.latent == b.gnn.latent &&
         a.gnn.message_passing == b.gnn.message_passing && a.gnn.mlp_hidden_layers == b.gnn.mlp_hidden_layers &&
         a.gnn.edge_envelope == b.gnn.edge_envelope && a.gnn.pairwise_decoder == b.gnn.pairwise_decoder &&
         fa.nearness_feature == fb.nearness_feature && fa.contact_normals == fb.contact_normals &&
         fa.contact_head == fb.contact_head && a.gravity == b.gravity &&
         a.gnn.node_in == b.gnn.node_in && a.dt == b.dt && a.particle_radius == b.particle_radius &&
         a.surface_particles == b.surface_particles;
}
// A resumed run must also keep its nearness onset, SDF gradient stencil, contact step and
// restitution; a fine-tune may change them (the weights' shapes do not depend on them).
bool same_run(const model::ModelConfig& a, const model::ModelConfig& b) {
  return same_structure(a, b) && a.features.nearness_onset == b.features.nearness_onset &&
         a.features.sdf_gradient_stencil == b.features.sdf_gradient_stencil &&
         a.gnn.contact_step == b.gnn.contact_step && a.gnn.contact_restitution == b.gnn.contact_restitution;
}

void write_curves(const fs::path& path, const model::TrainingState& st, const std::string& title) {
  io::PlotSeries train{"training loss", st.train_step, st.train_loss, {31, 119, 180}};
  io::PlotSeries valid{"validation loss", st.valid_step, st.valid_loss, {214, 39, 40}};
  valid.markers = true;
  io::PlotOptions opt;
  opt.title = title;
  opt.x_label = "step";
  opt.y_label = "loss (normalised acceleration, squared)";
  opt.log_y = true;
  std::vector<io::PlotSeries> series{train};
  if (!st.valid_step.empty()) series.push_back(valid);
  if (st.train_step.empty()) return;
  io::write_png(path, io::line_plot(series, opt));
}

void run_train(const fs::path& recipe_path, bool resume, std::int64_t steps_override) {
  Recipe r = parse_recipe(recipe_path);
  if (steps_override > 0) r.steps = steps_override;
  const DatasetIndex index = read_dataset_index(r.dataset);

  model::ModelConfig config;
  config.features = r.features;
  config.gnn = r.gnn;
  config.dt = index.dt;
  config.particle_radius = index.particle_radius;
  config.gravity = dataset_gravity(index);
  config.surface_particles = r.mode == model::FeatureMode::kGnsBaseline ? r.surface_particles : 2000;

  std::optional<model::Checkpoint> previous;
  if (fs::exists(r.checkpoint)) {
    if (!resume)
      fail("{} exists; pass --resume to continue that run, or remove it to start afresh", r.checkpoint.string());
    previous = model::load_checkpoint(r.checkpoint);
    if (!previous->training) fail("{}: a model file without training state cannot be resumed", r.checkpoint.string());
  } else if (resume) {
    fail("--resume: there is no checkpoint {} to continue", r.checkpoint.string());
  }

  // Limits before work (core/resources.h): the trajectories are held in memory as float positions.
  {
    const double bytes = index.load_bytes("train", r.train_scenes, r.surface_particles) +
                         index.load_bytes("valid", r.valid_scenes, r.surface_particles);
    check_fits_in_memory(bytes, fmt::format("training on {}", index.dir.string()),
                         fmt::format("its train and valid trajectories held as float positions, 12 B per "
                                     "particle and frame"));
  }
  const auto train = load_split(index, "train", r.train_scenes, r.surface_particles);
  const auto valid = load_split(index, "valid", r.valid_scenes, r.surface_particles);
  if (train.empty()) fail("dataset {}: the training split is empty", index.dir.string());
  // Container from the first scene's trajectory metadata: all scenes of a dataset share it.
  {
    const sph::Trajectory first = sph::read_trajectory(index.dir / index.train.front());
    config.features.container_lo = first.container_min;
    config.features.container_hi = first.container_max;
  }
  model::set_normalization(config, index.stats, r.settings.noise_std);

  model::Model<float> net(config);
  model::TrainingState state;
  if (previous) {
    if (!same_run(previous->model.config(), net.config()))
      fail("{}: its model differs from what {} and dataset {} give; resume with the recipe it was started with",
           r.checkpoint.string(), recipe_path.string(), index.dir.string());
    if (previous->model.config().features.vel_std != net.config().features.vel_std ||
        previous->model.config().acc_std != net.config().acc_std)
      fmt::print(stderr, "note: the dataset's statistics changed since the run started; keeping the checkpoint's normalisation\n");
    net = previous->model;
    state = *previous->training;
  } else if (!r.initial_weights.empty()) {
    // Fine-tuning: the weights and normalisation of another run, a fresh optimiser at step 0.
    const model::Checkpoint init = model::load_checkpoint(r.initial_weights);
    if (!same_structure(init.model.config(), net.config()))
      fail("{}: initial_weights {} hold a model that differs from what the recipe and dataset {} give",
           recipe_path.string(), r.initial_weights.string(), index.dir.string());
    // Its config and weights, with the recipe's nearness onset, SDF gradient stencil, contact step
    // and restitution (the settings a fine-tune may change).
    model::ModelConfig tuned = init.model.config();
    tuned.features.nearness_onset = config.features.nearness_onset;
    tuned.features.sdf_gradient_stencil = config.features.sdf_gradient_stencil;
    tuned.gnn.contact_step = config.gnn.contact_step;
    tuned.gnn.contact_restitution = config.gnn.contact_restitution;
    const model::ModelConfig& was = init.model.config();
    auto announce = [](const char* key, const auto& now, const auto& before) {
      if (now != before) fmt::print("fine-tuning with {} {} (initial_weights were trained with {})\n", key, now, before);
    };
    announce("nearness_onset", tuned.features.nearness_onset, was.features.nearness_onset);
    announce("sdf_gradient_stencil", tuned.features.sdf_gradient_stencil, was.features.sdf_gradient_stencil);
    announce("contact_step", model::to_string(tuned.gnn.contact_step), model::to_string(was.gnn.contact_step));
    announce("contact_restitution", tuned.gnn.contact_restitution, was.gnn.contact_restitution);
    net = model::Model<float>(tuned);
    net.params() = init.model.params();
    state.recipe = r.text;
  } else {
    net.init(r.settings.seed);
    state.recipe = r.text;
  }
  model::Trainer trainer(net, train, valid, r.settings);
  if (previous) trainer.restore_state(state);

  const fs::path curves = fs::path(r.checkpoint).replace_extension(".png");
  if (!r.checkpoint.parent_path().empty()) fs::create_directories(r.checkpoint.parent_path());
  auto draw = [&] {
    write_curves(curves, state, fmt::format("{} ({} L = {}, M = {})", r.checkpoint.filename().string(),
                                            to_string(r.mode), config.gnn.latent, config.gnn.message_passing));
  };
  // Under MPI every rank holds the same parameters and state (model/training.h); rank 0 writes.
  auto save = [&](double elapsed) {
    trainer.save_state(state);
    state.elapsed_s = elapsed;
    if (!cluster::is_root()) return;
    model::save_checkpoint(r.checkpoint, net, &state);
    if (trainer.average_weights().size() > 0) {
      // The weights' moving average as a model file of its own (rollout, evaluate, design read it).
      model::Model<float> average = net;
      average.params().values() = trainer.average_weights();
      model::save_checkpoint(fs::path(r.checkpoint).replace_extension(".ema.h5"), average);
    }
    draw();
  };
  // A stop signal reaches the ranks of an MPI job at different steps: they stop together at the
  // first step after any of them saw it.
  const auto stop_requested = [] { return cluster::size() > 1 ? cluster::sum(g_stop ? 1 : 0) > 0 : bool(g_stop); };

  if (cluster::is_root())
    fmt::print(stderr, "training {} (L = {}, M = {}, {} parameters) on {} train / {} valid scenes of {}, step {} -> {}{}\n",
               to_string(r.mode), config.gnn.latent, config.gnn.message_passing, net.params().size(), train.size(),
               valid.size(), index.name, trainer.steps(), r.steps,
               cluster::size() > 1 ? fmt::format(", data-parallel over {} MPI ranks", cluster::size()) : "");
  g_stop = false;
  auto old_int = std::signal(SIGINT, on_stop_signal);
  auto old_term = std::signal(SIGTERM, on_stop_signal);
  const auto start = std::chrono::steady_clock::now();
  const double elapsed0 = state.elapsed_s;
  auto elapsed = [&] {
    return elapsed0 + std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  };
  Progress progress("training", r.steps - trainer.steps(), 10.0);
  const std::int64_t first_step = trainer.steps();
  double curve_sum = 0;
  int curve_n = 0;
  double last_valid = state.valid_loss.empty() ? std::nan("") : state.valid_loss.back();
  bool stopped = false;
  try {
    while (trainer.steps() < r.steps && !(stopped = stop_requested())) {
      curve_sum += trainer.step();
      ++curve_n;
      const std::int64_t s = trainer.steps();
      if (s % r.curve_every == 0) {
        state.train_step.push_back(static_cast<double>(s));
        state.train_loss.push_back(curve_sum / curve_n);
        curve_sum = 0;
        curve_n = 0;
      }
      if (s % r.validate_every == 0 && !valid.empty()) {
        last_valid = trainer.validation_loss();
        state.valid_step.push_back(static_cast<double>(s));
        state.valid_loss.push_back(last_valid);
      }
      if (s % r.checkpoint_every == 0 || s == r.steps) save(elapsed());
      // "-" until the first curve point (curve_every steps) and the first validation.
      const std::string loss_text = state.train_loss.empty() ? "-" : fmt::format("{:.3e}", state.train_loss.back());
      const std::string valid_text = std::isnan(last_valid) ? "-" : fmt::format("{:.3e}", last_valid);
      progress.update(s - first_step,
                      fmt::format("loss {} valid {} |g| {:.2e}", loss_text, valid_text, trainer.last_gradient_norm()));
    }
  } catch (...) {
    std::signal(SIGINT, old_int);
    std::signal(SIGTERM, old_term);
    throw;
  }
  std::signal(SIGINT, old_int);
  std::signal(SIGTERM, old_term);
  if (stopped) {
    save(elapsed());
    progress.finish("interrupted");
    if (cluster::is_root())
      fmt::print("interrupted at step {}; checkpoint {} saved (continue with --resume)\n", trainer.steps(),
                 r.checkpoint.string());
    return;
  }
  progress.finish();
  if (cluster::size() > 1 && trainer.steps() > first_step && cluster::is_root())
    fmt::print(stderr, "MPI: {} ranks; on rank 0 the gradient transfer took {:.2f} % of the step time and waiting for the "
               "slowest rank {:.1f} % ({:.3f} and {:.3f} of {:.3f} s; {} floats per sample gradient)\n", cluster::size(),
               100 * trainer.communication_seconds() / std::max(trainer.step_seconds(), 1e-12),
               100 * trainer.wait_seconds() / std::max(trainer.step_seconds(), 1e-12), trainer.communication_seconds(),
               trainer.wait_seconds(), trainer.step_seconds(), net.params().size());
  if (!cluster::is_root()) return;
  if (trainer.steps() == first_step) draw();  // a finished run resumed: the checkpoint stays as it is
  // The fingerprint compares runs bit for bit, e.g. on 1 and K ranks.
  fmt::print("{}: {} steps in {:.0f} s of training, last training loss {:.4e}, validation loss {:.4e}; curves {}; "
             "parameter fingerprint {:016x}\n",
             r.checkpoint.string(), trainer.steps(), state.elapsed_s,
             state.train_loss.empty() ? std::nan("") : state.train_loss.back(), last_valid, curves.string(),
             model::parameter_fingerprint(net));
}

}  // namespace

void add_train_command(CLI::App& app) {
  struct Args {
    std::string recipe;
    bool resume = false;
    std::int64_t steps = 0;
  };
  auto a = std::make_shared<Args>();
  CLI::App* cmd = app.add_subcommand("train", "Train a learned simulator from a training recipe (checkpoints, resumable)");
  cmd->add_option("recipe", a->recipe, "training recipe TOML (problems/training/*.toml)")->required()->check(CLI::ExistingFile);
  cmd->add_flag("--resume", a->resume, "continue from the recipe's checkpoint");
  cmd->add_option("--steps", a->steps, "train to this many steps instead of the recipe's")->check(CLI::Range(std::int64_t{1}, std::int64_t{1000000000000}));
  cmd->callback([a] { run_train(a->recipe, a->resume, a->steps); });
}

}  // namespace surfsup::apps
