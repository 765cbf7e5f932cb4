#pragma once
// Model checkpoints in HDF5 (DESIGN.md, model/), schema "surfsup.model", version 1:
//   /config              attributes: every ModelConfig field (mode as its name, vectors as
//                        3-element double arrays, wall_features and sdf_gradient_taper as
//                        int 0/1; sdf_gradient_taper may be absent: 0)
//   /params/values       float32 [P], the flat parameter vector
//   /params/slices       names: string (one per line), rows, cols, offset: int64 [S]
//   /training            optional; present in training checkpoints:
//     step (attr), seed (attr), elapsed_s (attr), rng (string: the sampler's engine state),
//     adam_m, adam_v float32 [P], ema float32 [P] (optional: the weights' moving average),
//     recipe (string: the training recipe TOML),
//     curves/{train_step, train_loss, valid_step, valid_loss} float64
// A model file for rollout and design needs only /config and /params. Loading checks that the
// stored slice table is exactly the layout the stored config builds, so a file edited by hand or
// written by another version cannot be read into the wrong weights.
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "model/model.h"

namespace surfsup::model {

inline constexpr const char* kModelSchema = "surfsup.model";
inline constexpr int kModelVersion = 1;

// What resuming a training run needs beyond the weights.
struct TrainingState {
  std::int64_t step = 0;        // optimiser steps taken
  std::uint64_t seed = 0;
  double elapsed_s = 0.0;       // training wall time so far
  std::string rng;              // std::mt19937_64 state as written by operator<<
  Eigen::VectorXf adam_m, adam_v;  // P each (empty before the first step)
  Eigen::VectorXf ema;             // P, the weights' exponential moving average (empty: none)
  std::string recipe;           // the recipe TOML text the run was started with
  std::vector<double> train_step, train_loss, valid_step, valid_loss;
};

// Writes atomically. `training` may be null (a model file only).
void save_checkpoint(const std::filesystem::path& path, const Model<float>& model,
                     const TrainingState* training = nullptr);

struct Checkpoint {
  Model<float> model;
  std::optional<TrainingState> training;
};

// Error naming the file on a missing file, a wrong schema or version, a bad config, or a
// parameter table that does not match the config.
Checkpoint load_checkpoint(const std::filesystem::path& path);
Model<float> load_model(const std::filesystem::path& path);

}  // namespace surfsup::model
