#include "model/checkpoint.h"

#include <sstream>

#include "core/error.h"
#include "io/hdf5.h"

namespace surfsup::model {
namespace {

std::vector<double> as_vec(const Eigen::Vector3d& v) { return {v[0], v[1], v[2]}; }

Eigen::Vector3d as_vector3(const io::Group& g, const std::string& name, const std::string& file) {
  const auto v = g.get_attr<std::vector<double>>(name);
  if (v.size() != 3) fail("{}: config attribute '{}' has {} values, expected 3", file, name, v.size());
  return {v[0], v[1], v[2]};
}

void write_config(io::Group& g, const ModelConfig& c) {
  g.set_attr("mode", std::string(to_string(c.features.mode)));
  g.set_attr("radius", c.features.radius);
  g.set_attr("num_velocities", c.features.num_velocities);
  g.set_attr("vel_mean", as_vec(c.features.vel_mean));
  g.set_attr("vel_std", as_vec(c.features.vel_std));
  g.set_attr("wall_features", c.features.wall_features ? 1 : 0);
  g.set_attr("container_lo", as_vec(c.features.container_lo));
  g.set_attr("container_hi", as_vec(c.features.container_hi));
  g.set_attr("sdf_gradient_taper", c.features.sdf_gradient_taper ? 1 : 0);
  g.set_attr("smooth_clip", c.features.smooth_clip ? 1 : 0);
  g.set_attr("history_accelerations", c.features.history_accelerations ? 1 : 0);
  g.set_attr("relative_velocities", c.features.relative_velocities ? 1 : 0);
  if (c.features.history_accelerations) g.set_attr("acc_scale", as_vec(c.features.acc_scale));
  g.set_attr("latent", static_cast<std::int64_t>(c.gnn.latent));
  g.set_attr("message_passing", c.gnn.message_passing);
  g.set_attr("mlp_hidden_layers", c.gnn.mlp_hidden_layers);
  g.set_attr("node_in", static_cast<std::int64_t>(c.gnn.node_in));
  g.set_attr("edge_in", static_cast<std::int64_t>(c.gnn.edge_in));
  g.set_attr("out_dim", static_cast<std::int64_t>(c.gnn.out_dim));
  g.set_attr("edge_envelope", c.gnn.edge_envelope ? 1 : 0);
  g.set_attr("acc_mean", as_vec(c.acc_mean));
  g.set_attr("acc_std", as_vec(c.acc_std));
  g.set_attr("dt", c.dt);
  g.set_attr("particle_radius", c.particle_radius);
  g.set_attr("surface_particles", c.surface_particles);
  // Written only when on, so files without the pairwise decoder stay as before.
  if (c.gnn.pairwise_decoder) {
    g.set_attr("pairwise_forces", 1);
    g.set_attr("gravity", as_vec(c.gravity));
  }
  if (c.features.nearness_onset != 0) g.set_attr("nearness_onset", c.features.nearness_onset);  // written when set
  if (c.features.contact_normals) g.set_attr("contact_normals", 1);                            // written when on
  if (c.features.contact_head) g.set_attr("contact_head", 1);                                  // written when on
  if (c.features.sdf_gradient_stencil != 0) g.set_attr("sdf_gradient_stencil", c.features.sdf_gradient_stencil);  // when set
  if (c.gnn.contact_step != ContactStep::kFree) g.set_attr("contact_step", std::string(to_string(c.gnn.contact_step)));  // when not free
  if (c.gnn.contact_restitution != 1.0) g.set_attr("contact_restitution", c.gnn.contact_restitution);  // when not 1
}

ModelConfig read_config(const io::Group& g, const std::string& file) {
  ModelConfig c;
  c.features.mode = parse_feature_mode(g.get_attr<std::string>("mode"));
  c.features.radius = g.get_attr<double>("radius");
  c.features.num_velocities = g.get_attr<int>("num_velocities");
  c.features.vel_mean = as_vector3(g, "vel_mean", file);
  c.features.vel_std = as_vector3(g, "vel_std", file);
  c.features.wall_features = g.get_attr<int>("wall_features") != 0;
  c.features.container_lo = as_vector3(g, "container_lo", file);
  c.features.container_hi = as_vector3(g, "container_hi", file);
  // Absent in files written before the taper existed: those models were trained without it.
  c.features.sdf_gradient_taper = g.has_attr("sdf_gradient_taper") && g.get_attr<int>("sdf_gradient_taper") != 0;
  c.features.smooth_clip = g.has_attr("smooth_clip") && g.get_attr<int>("smooth_clip") != 0;  // absent: before session 14
  // Absent before session 15: off.
  c.features.history_accelerations = g.has_attr("history_accelerations") && g.get_attr<int>("history_accelerations") != 0;
  // absent: before session 17
  c.features.relative_velocities = g.has_attr("relative_velocities") && g.get_attr<int>("relative_velocities") != 0;
  if (c.features.history_accelerations) c.features.acc_scale = as_vector3(g, "acc_scale", file);
  c.gnn.latent = g.get_attr<std::int64_t>("latent");
  c.gnn.message_passing = g.get_attr<int>("message_passing");
  c.gnn.mlp_hidden_layers = g.get_attr<int>("mlp_hidden_layers");
  c.gnn.node_in = g.get_attr<std::int64_t>("node_in");
  c.gnn.edge_in = g.get_attr<std::int64_t>("edge_in");
  c.gnn.out_dim = g.get_attr<std::int64_t>("out_dim");
  // Absent in files written before the envelope existed: those models aggregate plain sums.
  c.gnn.edge_envelope = g.has_attr("edge_envelope") && g.get_attr<int>("edge_envelope") != 0;
  c.acc_mean = as_vector3(g, "acc_mean", file);
  c.acc_std = as_vector3(g, "acc_std", file);
  c.dt = g.get_attr<double>("dt");
  c.particle_radius = g.get_attr<double>("particle_radius");
  c.surface_particles = g.get_attr<int>("surface_particles");
  // absent: before session 18 (no pairwise decoder)
  if (g.has_attr("pairwise_forces") && g.get_attr<int>("pairwise_forces") != 0) {
    c.features.nearness_feature = true;
    c.gnn.pairwise_decoder = true;
    c.gravity = as_vector3(g, "gravity", file);
  }
  // absent: before session 20 (the taper itself)
  if (g.has_attr("nearness_onset")) c.features.nearness_onset = g.get_attr<double>("nearness_onset");
  c.features.contact_normals = g.has_attr("contact_normals") && g.get_attr<int>("contact_normals") != 0;  // absent: before session 20
  c.features.contact_head = g.has_attr("contact_head") && g.get_attr<int>("contact_head") != 0;  // absent: before session 21
  // absent: the exact gradient (every model before session 32)
  if (g.has_attr("sdf_gradient_stencil")) c.features.sdf_gradient_stencil = g.get_attr<double>("sdf_gradient_stencil");
  // absent: the free head, and every file before session 22 (session 21's inelastic runs, which
  // wrote an int "inelastic_contacts", were not kept)
  if (g.has_attr("contact_step")) c.gnn.contact_step = parse_contact_step(g.get_attr<std::string>("contact_step"));
  // absent: 1 (elastic), every file before session 24
  if (g.has_attr("contact_restitution")) c.gnn.contact_restitution = g.get_attr<double>("contact_restitution");
  return c;
}

std::string join_lines(const std::vector<ad::ParamSlice>& slices) {
  std::string out;
  for (const auto& s : slices) {
    out += s.name;
    out += '\n';
  }
  return out;
}

std::vector<std::string> split_lines(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) out.push_back(line);
  return out;
}

}  // namespace

void save_checkpoint(const std::filesystem::path& path, const Model<float>& model, const TrainingState* training) {
  io::H5File file = io::H5File::create(path, kModelSchema, kModelVersion);
  io::Group config = file.create_group("config");
  write_config(config, model.config());

  const ad::ParamBuffer<float>& p = model.params();
  io::Group params = file.create_group("params");
  const Eigen::VectorXf values = p.values();
  params.write("values", values);
  io::Group slices = params.create_group("slices");
  std::vector<std::int64_t> rows, cols, offset;
  for (const auto& s : p.slices()) {
    rows.push_back(s.rows);
    cols.push_back(s.cols);
    offset.push_back(s.offset);
  }
  slices.write_string("names", join_lines(p.slices()));
  slices.write("rows", rows);
  slices.write("cols", cols);
  slices.write("offset", offset);

  if (training) {
    const TrainingState& t = *training;
    const bool has_adam = t.adam_m.size() > 0 || t.adam_v.size() > 0;
    if (has_adam && (t.adam_m.size() != p.size() || t.adam_v.size() != p.size()))
      fail("{}: Adam state has {} and {} values for {} parameters", path.string(), t.adam_m.size(),
           t.adam_v.size(), p.size());
    io::Group g = file.create_group("training");
    g.set_attr("step", t.step);
    g.set_attr("seed", static_cast<std::int64_t>(t.seed));
    g.set_attr("elapsed_s", t.elapsed_s);
    g.write_string("rng", t.rng);
    g.write_string("recipe", t.recipe);
    if (has_adam) {
      g.write("adam_m", t.adam_m);
      g.write("adam_v", t.adam_v);
    }
    if (t.ema.size() > 0) {
      if (t.ema.size() != p.size())
        fail("{}: the weights' average has {} values for {} parameters", path.string(), t.ema.size(), p.size());
      g.write("ema", t.ema);
    }
    io::Group c = g.create_group("curves");
    c.write("train_step", t.train_step);
    c.write("train_loss", t.train_loss);
    c.write("valid_step", t.valid_step);
    c.write("valid_loss", t.valid_loss);
  }
  file.commit();
}

Checkpoint load_checkpoint(const std::filesystem::path& path) {
  const std::string file_name = path.string();
  io::H5File file = io::H5File::open(path, kModelSchema, kModelVersion);
  ModelConfig config;
  try {
    config = read_config(file.group("config"), file_name);
    config.validate();
  } catch (const Error& e) {
    fail("{}: invalid model config: {}", file_name, e.what());
  }
  Checkpoint out{Model<float>(config), std::nullopt};
  ad::ParamBuffer<float>& p = out.model.params();

  const io::Group params = file.group("params");
  const io::Group slices = params.group("slices");
  const auto names = split_lines(slices.read_string("names"));
  const auto rows = slices.read<std::vector<std::int64_t>>("rows");
  const auto cols = slices.read<std::vector<std::int64_t>>("cols");
  const auto offset = slices.read<std::vector<std::int64_t>>("offset");
  const auto& expected = p.slices();
  if (names.size() != expected.size() || rows.size() != expected.size() || cols.size() != expected.size() ||
      offset.size() != expected.size())
    fail("{}: the parameter table has {} slices, but its config ({} L = {}, M = {}) builds {}", file_name,
         names.size(), to_string(config.features.mode), config.gnn.latent, config.gnn.message_passing,
         expected.size());
  for (std::size_t i = 0; i < expected.size(); ++i) {
    const ad::ParamSlice& s = expected[i];
    if (names[i] != s.name || rows[i] != s.rows || cols[i] != s.cols || offset[i] != s.offset)
      fail("{}: parameter slice {} is '{}' {} x {} at {}, but the config builds '{}' {} x {} at {}", file_name, i,
           names[i], rows[i], cols[i], offset[i], s.name, s.rows, s.cols, s.offset);
  }
  const auto values = params.read<Eigen::VectorXf>("values");
  if (values.size() != p.size())
    fail("{}: {} parameter values for a layout of {}", file_name, values.size(), p.size());
  if (!values.allFinite()) fail("{}: the parameters contain NaN or infinite values", file_name);
  p.values() = values;

  if (file.has("training")) {
    const io::Group g = file.group("training");
    TrainingState t;
    t.step = g.get_attr<std::int64_t>("step");
    t.seed = static_cast<std::uint64_t>(g.get_attr<std::int64_t>("seed"));
    t.elapsed_s = g.get_attr<double>("elapsed_s");
    t.rng = g.read_string("rng");
    t.recipe = g.read_string("recipe");
    if (g.has("adam_m")) {
      t.adam_m = g.read<Eigen::VectorXf>("adam_m");
      t.adam_v = g.read<Eigen::VectorXf>("adam_v");
      if (t.adam_m.size() != p.size() || t.adam_v.size() != p.size())
        fail("{}: Adam state has {} and {} values for {} parameters", file_name, t.adam_m.size(), t.adam_v.size(),
             p.size());
    }
    if (g.has("ema")) {
      t.ema = g.read<Eigen::VectorXf>("ema");
      if (t.ema.size() != p.size())
        fail("{}: the weights' average has {} values for {} parameters", file_name, t.ema.size(), p.size());
    }
    const io::Group c = g.group("curves");
    t.train_step = c.read<std::vector<double>>("train_step");
    t.train_loss = c.read<std::vector<double>>("train_loss");
    t.valid_step = c.read<std::vector<double>>("valid_step");
    t.valid_loss = c.read<std::vector<double>>("valid_loss");
    out.training = std::move(t);
  }
  return out;
}

Model<float> load_model(const std::filesystem::path& path) { return std::move(load_checkpoint(path).model); }

}  // namespace surfsup::model
