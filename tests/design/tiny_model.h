#pragma once
// A tiny random learned simulator for design tests (no training): L = 8, one message-passing
// block, R = 0.09 m, the unit-cube container of test::base_problem, SPH's radius and dt.
#include "model/model.h"

namespace surfsup::design::test {

inline model::ModelConfig tiny_config() {
  model::ModelConfig c;
  c.features.radius = 0.09;
  c.features.vel_std = Eigen::Vector3d::Constant(5e-3);
  c.features.vel_mean = Eigen::Vector3d(0, 0, -2e-3);
  c.features.container_lo = Eigen::Vector3d::Zero();
  c.features.container_hi = Eigen::Vector3d::Ones();
  c.acc_std = Eigen::Vector3d::Constant(1e-4);
  c.acc_mean = Eigen::Vector3d(0, 0, -9.81 * c.dt * c.dt);
  c.gnn = model::GnnConfig::small(model::FeatureBuilder(c.features).node_dim());
  c.gnn.latent = 8;
  c.gnn.message_passing = 1;
  return c;
}

template <class T>
model::Model<T> tiny_model(std::uint64_t seed = 5) {
  model::Model<T> m(tiny_config());
  m.init(seed);
  return m;
}

}  // namespace surfsup::design::test
