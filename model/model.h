#pragma once
// A learned simulator's definition and weights: what a checkpoint holds and what training,
// rollout and the adjoint rollout share.
//
// ModelConfig fixes everything the network's inputs and outputs mean:
//   features   FeatureConfig (mode, R, history length, container, velocity normalisation with
//              the training noise already folded in: vel_std = sqrt(std^2 + sigma^2))
//   gnn        GnnConfig (node_in must equal FeatureBuilder(features).node_dim())
//   acc_mean, acc_std   the decoder's output a_norm maps to a = a_norm * acc_std + acc_mean
//              (m per frame^2, per dimension; acc_std with the noise folded in)
//   dt, particle_radius the dataset's frame spacing (s) and SPH particle radius (m); a scene
//              simulated with a model must match them (design-problem validation)
//   surface_particles   GNS baseline only: kinematic particles sampled on the surface mesh
//   gravity    m/s^2, the dataset's; with gnn.pairwise_decoder (which needs
//              features.nearness_feature) the network's output offset is gravity dt^2 normalised,
//              and its gate the nearness column, so a node far from every solid and wall
//              accelerates at gravity plus pair forces that cancel over the fluid (model/gnn.h).
//              The Gnn gets that derived config (gnn().config()); config().gnn is as stored.
// Integration (DESIGN.md): v' = v + a, p' = p + v', in metres per frame.
//
// Model<T> owns the parameters (ad::ParamBuffer<T>, layout fixed by the Gnn) next to the network
// and feature builder that read them. Float for training and production, double for checks;
// cast<U>() converts the weights.
#include <random>

#include <Eigen/Core>

#include "ad/params.h"
#include "model/features.h"
#include "model/gnn.h"

namespace surfsup::model {

struct ModelConfig {
  FeatureConfig features;
  GnnConfig gnn;
  Eigen::Vector3d acc_mean = Eigen::Vector3d::Zero();  // m per frame^2
  Eigen::Vector3d acc_std = Eigen::Vector3d::Ones();   // m per frame^2, > 0
  double dt = 0.005;               // s per frame
  double particle_radius = 0.025;  // m
  int surface_particles = 2000;    // GNS baseline
  Eigen::Vector3d gravity = Eigen::Vector3d(0.0, 0.0, -9.81);  // m/s^2

  // Throws Error naming the offending field (including gnn.node_in that does not match the
  // features, or a mode/surface_particles mismatch).
  void validate() const;
};

template <class T>
class Model {
 public:
  // Validates the config; parameters are all zero until init() or assignment.
  explicit Model(const ModelConfig& config);
  Model(const Model& other);
  Model& operator=(const Model& other);

  const ModelConfig& config() const { return config_; }
  const FeatureBuilder& features() const { return features_; }
  const Gnn<T>& gnn() const { return gnn_; }
  ad::ParamBuffer<T>& params() { return params_; }
  const ad::ParamBuffer<T>& params() const { return params_; }

  // Gnn::init from this seed.
  void init(std::uint64_t seed);

  // The same model with the weights converted to U.
  template <class U>
  Model<U> cast() const;

  // a = a_norm * acc_std + acc_mean, row-wise (N x 3), and its inverse.
  Eigen::Vector3d denormalize_acceleration(const Eigen::Vector3d& a_norm) const {
    return a_norm.cwiseProduct(config_.acc_std) + config_.acc_mean;
  }
  Eigen::Vector3d normalize_acceleration(const Eigen::Vector3d& a) const {
    return (a - config_.acc_mean).cwiseQuotient(config_.acc_std);
  }

 private:
  ModelConfig config_;
  FeatureBuilder features_;
  ad::ParamBuffer<T> params_;
  Gnn<T> gnn_;  // after params_: its constructor adds the slices
};

template <class T>
template <class U>
Model<U> Model<T>::cast() const {
  Model<U> out(config_);
  out.params() = params_.template cast<U>();
  return out;
}

extern template class Model<float>;
extern template class Model<double>;

}  // namespace surfsup::model
