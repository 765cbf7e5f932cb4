#include "model/model.h"

#include <cmath>

#include "core/error.h"

namespace surfsup::model {

void ModelConfig::validate() const {
  features.validate();
  // The contact step's fields are derived below (network_config) and checked with them when the
  // network is built; here the rest of the network's config.
  GnnConfig underived = gnn;
  underived.contact_step = ContactStep::kFree;
  underived.contact_restitution = 1.0;
  underived.validate();
  const FeatureBuilder builder(features);
  if (gnn.node_in != builder.node_dim()) {
    fail("model config: gnn.node_in = {} but the {} features have {} columns", gnn.node_in,
         to_string(features.mode), builder.node_dim());
  }
  if (gnn.edge_in != builder.edge_dim())
    fail("model config: gnn.edge_in = {} but the {} features have {} edge columns", gnn.edge_in, to_string(features.mode),
         builder.edge_dim());
  if (gnn.out_dim != 3) fail("model config: gnn.out_dim = {} must be 3 (an acceleration)", gnn.out_dim);
  if (!acc_mean.allFinite()) fail("model config: acc_mean must be finite");
  if (!acc_std.allFinite() || (acc_std.array() <= 0).any()) {
    fail("model config: acc_std ({}, {}, {}) must be positive and finite", acc_std[0], acc_std[1], acc_std[2]);
  }
  if (!(dt > 0) || !std::isfinite(dt)) fail("model config: dt = {} must be positive", dt);
  if (!(particle_radius > 0) || !std::isfinite(particle_radius)) {
    fail("model config: particle_radius = {} must be positive", particle_radius);
  }
  if (gnn.pairwise_decoder && !features.nearness_feature)
    fail("model config: the pairwise decoder needs the nearness feature (its gate, or with contact_normals an input), which is off");
  if (gnn.gate_column >= 0 || gnn.out_offset != std::array<double, 3>{0.0, 0.0, 0.0} || gnn.contact_column >= 0 ||
      gnn.out_scale != std::array<double, 3>{1.0, 1.0, 1.0} || gnn.contact_slot_column >= 0 || gnn.contact_slots != 0 ||
      gnn.contact_speed_scale != 1.0 || gnn.contact_softness != 0.0 || gnn.out_mean != std::array<double, 3>{0.0, 0.0, 0.0})
    fail("model config: gnn.gate_column, contact_column, contact_slot_column, contact_slots, contact_speed_scale, "
         "contact_softness, out_offset, out_scale and out_mean are derived (leave them unset)");
  if (features.contact_normals && !gnn.pairwise_decoder)
    fail("model config: contact_normals gates the pairwise decoder's node term, which is off");
  if (features.contact_head && !gnn.pairwise_decoder)
    fail("model config: contact_head is the pairwise decoder's node term, which is off");
  if (gnn.contact_step != ContactStep::kFree && !features.contact_head)
    fail("model config: contact_step {} is a way of the contact head's, which is off", to_string(gnn.contact_step));
  if (gnn.contact_step != ContactStep::kFree && !(gravity.norm() * dt * dt > 0))
    fail("model config: contact_step {} takes its softness from gravity's speed per frame, |g| dt^2, which is 0",
         to_string(gnn.contact_step));
  if (!gravity.allFinite()) fail("model config: gravity must be finite");
  if (features.mode == FeatureMode::kGnsBaseline && surface_particles < 1) {
    fail("model config: surface_particles = {} must be at least 1 for the GNS baseline", surface_particles);
  }
}

namespace {
const ModelConfig& validated(const ModelConfig& c) {
  c.validate();
  return c;
}

// The network's config with the pairwise decoder's gate column and offset filled in.
GnnConfig network_config(const ModelConfig& c) {
  GnnConfig g = c.gnn;
  if (!g.pairwise_decoder) return g;
  const NodeFeatureLayout layout = FeatureBuilder(c.features).layout();
  if (c.features.contact_normals) {
    g.contact_column = layout.contact;
    g.out_scale = {c.acc_std[0], c.acc_std[1], c.acc_std[2]};
  } else if (c.features.contact_head) {
    g.contact_slot_column = layout.contact_slots;
    g.contact_slots = layout.num_contact_slots;
    g.out_scale = {c.acc_std[0], c.acc_std[1], c.acc_std[2]};
    if (g.contact_step != ContactStep::kFree) {
      // v_n is stored over mean(vel_std); the ramp rounds off below gravity's speed gain per frame.
      g.contact_speed_scale = c.features.vel_std.mean();
      g.contact_softness = c.gravity.norm() * c.dt * c.dt;
      g.out_mean = {c.acc_mean[0], c.acc_mean[1], c.acc_mean[2]};
    }
  } else {
    g.gate_column = layout.nearness;
  }
  const Eigen::Vector3d offset = (c.gravity * (c.dt * c.dt) - c.acc_mean).cwiseQuotient(c.acc_std);
  g.out_offset = {offset[0], offset[1], offset[2]};
  return g;
}
}  // namespace

template <class T>
Model<T>::Model(const ModelConfig& config)
    : config_(validated(config)), features_(config_.features), gnn_(params_, network_config(config_)) {}

template <class T>
Model<T>::Model(const Model& other) : Model(other.config_) {
  params_ = other.params_;
}

template <class T>
Model<T>& Model<T>::operator=(const Model& other) {
  if (this != &other) {
    Model copy(other);
    config_ = copy.config_;
    features_ = copy.features_;
    params_ = copy.params_;
    gnn_ = copy.gnn_;
  }
  return *this;
}

template <class T>
void Model<T>::init(std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  gnn_.init(params_, rng);
}

template class Model<float>;
template class Model<double>;

}  // namespace surfsup::model
