#include "apps/training_recipe.h"

#include "core/atomic_path.h"
#include "core/error.h"
#include "core/toml_reader.h"

namespace surfsup::apps {
namespace fs = std::filesystem;

Recipe parse_recipe(const fs::path& path) {
  Recipe r;
  r.text = read_file(path);
  const toml::table doc = parse_toml(r.text, path.string());
  const TomlReader root(doc, path.string(), "");
  root.allow_only({"data", "model", "training", "output"});

  const TomlReader data = root.sub("data");
  data.allow_only({"dataset", "train_scenes", "valid_scenes"});
  r.dataset = data.string("dataset");
  r.train_scenes = static_cast<int>(data.integer_or("train_scenes", -1));
  r.valid_scenes = static_cast<int>(data.integer_or("valid_scenes", -1));

  const TomlReader m = root.sub("model");
  m.allow_only({"kind", "latent", "message_passing", "mlp_hidden_layers", "radius", "num_velocities", "wall_features",
                "sdf_gradient_taper", "smooth_clip", "history_accelerations", "relative_velocities", "edge_envelope", "pairwise_forces",
                "nearness_onset", "contact_normals", "contact_head", "contact_step", "contact_restitution",
                "sdf_gradient_stencil", "surface_particles"});
  try {
    r.mode = model::parse_feature_mode(m.string("kind"));
  } catch (const Error& e) {
    m.fail_at("kind", e.what());
  }
  r.features.mode = r.mode;
  r.features.radius = m.number("radius");
  m.check_range("radius", r.features.radius, 1e-6, 10.0);
  r.features.num_velocities = static_cast<int>(m.integer_in("num_velocities", 5, 1, 20));
  r.features.wall_features = m.boolean_or("wall_features", true);
  r.features.sdf_gradient_taper = m.boolean_or("sdf_gradient_taper", false);
  r.features.smooth_clip = m.boolean_or("smooth_clip", false);
  r.features.history_accelerations = m.boolean_or("history_accelerations", false);
  r.features.relative_velocities = m.boolean_or("relative_velocities", false);
  const bool pairwise = m.boolean_or("pairwise_forces", false);
  r.features.nearness_feature = pairwise;
  r.features.contact_normals = m.boolean_or("contact_normals", false);
  if (r.features.contact_normals && !pairwise) m.fail_at("contact_normals", "contact_normals needs pairwise_forces = true");
  r.features.contact_head = m.boolean_or("contact_head", false);
  if (r.features.contact_head && !pairwise) m.fail_at("contact_head", "contact_head needs pairwise_forces = true");
  if (r.features.contact_head && r.mode == model::FeatureMode::kGnsBaseline && !r.features.wall_features)
    m.fail_at("contact_head", "contact_head in the gns_baseline mode needs wall_features = true (the walls are its only contacts)");
  model::ContactStep contact_step = model::ContactStep::kFree;
  if (m.has("contact_step")) {
    try {
      contact_step = model::parse_contact_step(m.string("contact_step"));
    } catch (const Error& e) {
      m.fail_at("contact_step", e.what());
    }
  }
  if (contact_step != model::ContactStep::kFree && !r.features.contact_head)
    m.fail_at("contact_step", "contact_step = \"" + std::string(model::to_string(contact_step)) + "\" needs contact_head = true");
  if (r.features.contact_head && r.features.contact_normals)
    m.fail_at("contact_head", "contact_head and contact_normals both define the node's own term; set one");
  if (m.has("nearness_onset")) {
    if (!r.features.relative_velocities && !pairwise)
      m.fail_at("nearness_onset", "the nearness is used only with relative_velocities or pairwise_forces");
    r.features.nearness_onset = m.number("nearness_onset");
    m.check_range("nearness_onset", r.features.nearness_onset, 0.0, 0.95);
  }
  if (r.features.sdf_gradient_taper && r.mode != model::FeatureMode::kSurfsup)
    m.fail_at("sdf_gradient_taper", "only the surfsup kind has SDF features");
  if (m.has("sdf_gradient_stencil")) {
    if (r.mode != model::FeatureMode::kSurfsup) m.fail_at("sdf_gradient_stencil", "only the surfsup kind has SDF features");
    r.features.sdf_gradient_stencil = m.number("sdf_gradient_stencil");
    if (!(r.features.sdf_gradient_stencil >= 0 && r.features.sdf_gradient_stencil < r.features.radius))
      m.fail_at("sdf_gradient_stencil", fmt::format("{} m must lie in [0, radius = {} m)", r.features.sdf_gradient_stencil,
                                                    r.features.radius));
  }
  const model::FeatureBuilder probe(r.features);
  r.gnn = model::GnnConfig::small(probe.node_dim());
  r.gnn.edge_in = probe.edge_dim();
  r.gnn.latent = m.integer_in("latent", r.gnn.latent, 1, 4096);
  r.gnn.message_passing = static_cast<int>(m.integer_in("message_passing", r.gnn.message_passing, 0, 100));
  r.gnn.mlp_hidden_layers = static_cast<int>(m.integer_in("mlp_hidden_layers", r.gnn.mlp_hidden_layers, 0, 10));
  r.gnn.edge_envelope = m.boolean_or("edge_envelope", false);
  r.gnn.pairwise_decoder = pairwise;
  r.gnn.contact_step = contact_step;
  if (m.has("contact_restitution")) {
    if (contact_step != model::ContactStep::kPassive)
      m.fail_at("contact_restitution", "contact_restitution bounds contact_step = \"passive\" only");
    r.gnn.contact_restitution = m.number("contact_restitution");
    m.check_range("contact_restitution", r.gnn.contact_restitution, 0.0, 1.0);
  }
  r.surface_particles = static_cast<int>(m.integer_or("surface_particles", r.mode == model::FeatureMode::kGnsBaseline ? 2000 : 0));
  if (r.mode == model::FeatureMode::kGnsBaseline) m.check_range("surface_particles", r.surface_particles, 1, 1000000);
  else if (m.has("surface_particles")) m.fail_at("surface_particles", "only the gns_baseline kind has surface particles");

  const TomlReader t = root.sub("training");
  t.allow_only({"steps", "batch_size", "seed", "noise_std", "lambda", "alpha", "lid_lambda", "impact_lambda", "impact_speed", "inward_lambda", "free_lambda", "rollout_steps", "rollout_near_one_step", "initial_weights", "ema_decay", "clip_norm", "validation_samples",
                "validate_every", "checkpoint_every", "curve_every", "learning_rate"});
  r.steps = t.integer("steps");
  t.check_range("steps", static_cast<double>(r.steps), 1, 1e12);
  auto& s = r.settings;
  s.batch_size = static_cast<int>(t.integer_in("batch_size", s.batch_size, 1, 1024));
  s.seed = static_cast<std::uint64_t>(t.integer_or("seed", 1));
  s.noise_std = t.number_in("noise_std", s.noise_std, 0, 1);
  s.lambda = t.number_in("lambda", s.lambda, 1e-12, 1e12);
  s.lid_lambda = t.number_in("lid_lambda", s.lid_lambda, 1e-12, 1e12);
  s.impact_lambda = t.number_in("impact_lambda", s.impact_lambda, 1e-12, 1e12);
  s.impact_speed = t.number_in("impact_speed", s.impact_speed, 1e-6, 1e3);
  s.inward_lambda = t.number_in("inward_lambda", s.inward_lambda, 1.0, 1e12);
  s.free_lambda = t.number_in("free_lambda", s.free_lambda, 1e-12, 1e12);
  s.rollout_steps = static_cast<int>(t.integer_in("rollout_steps", s.rollout_steps, 1, 1000));
  if (s.rollout_steps > 1 && s.inward_lambda != 1.0)
    t.fail_at("rollout_steps", "inward_lambda works with the one-step loss only (rollout_steps = 1)");
  s.rollout_near_one_step = t.boolean_or("rollout_near_one_step", false);
  if (s.rollout_near_one_step && s.rollout_steps == 1)
    t.fail_at("rollout_near_one_step", "needs the multi-step loss (rollout_steps > 1)");
  if (t.has("initial_weights")) r.initial_weights = t.string("initial_weights");
  s.ema_decay = t.number_in("ema_decay", s.ema_decay, 0.0, 0.999999);
  s.alpha = t.number_in("alpha", 0.0, 0, 10);
  s.adam.clip_norm = t.number_in("clip_norm", 0.0, 0, 1e12);
  s.validation_samples = static_cast<int>(t.integer_in("validation_samples", s.validation_samples, 0, 100000));
  r.validate_every = t.integer_in("validate_every", r.validate_every, 1, 1e12);
  r.checkpoint_every = t.integer_in("checkpoint_every", r.checkpoint_every, 1, 1e12);
  r.curve_every = t.integer_in("curve_every", r.curve_every, 1, 1e12);
  if (t.has("learning_rate")) {
    const TomlReader lr = t.sub("learning_rate");
    lr.allow_only({"initial", "final", "decay", "decay_steps"});
    s.adam.lr_initial = lr.number_or("initial", s.adam.lr_initial);
    s.adam.lr_final = lr.number_or("final", s.adam.lr_final);
    s.adam.decay = lr.number_or("decay", s.adam.decay);
    s.adam.decay_steps = lr.number_or("decay_steps", s.adam.decay_steps);
    try {
      s.adam.validate();
    } catch (const Error& e) {
      t.fail_at("learning_rate", e.what());
    }
  }
  const TomlReader o = root.sub("output");
  o.allow_only({"checkpoint"});
  r.checkpoint = o.string("checkpoint");
  return r;
}

}  // namespace surfsup::apps
