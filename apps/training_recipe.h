#pragma once
// The training recipe of `surfsup train` (problems/training/*.toml), read with located errors.
//
// Recipe (problems/training/*.toml; every key listed, unknown keys are errors):
//   [data]
//   dataset = "data/primshapes"        # folder with index.json (surfsup generate)
//   train_scenes = -1                  # use the first N training scenes (-1: all)
//   valid_scenes = -1
//   [model]
//   kind = "surfsup"                   # surfsup | gns_baseline
//   latent = 64                        # L
//   message_passing = 5                # M
//   mlp_hidden_layers = 2
//   radius = 0.09                      # R (m)
//   num_velocities = 5
//   wall_features = true
//   sdf_gradient_taper = false         # surfsup: grad F tapered to 0 at F = R (model/features.h)
//   smooth_clip = false                # F / R and wall distances / R reach 1 at R with zero slope (C1)
//   history_accelerations = false      # the history's accelerations as features, at the output's scale
//   relative_velocities = false        # Galilean-invariant velocity inputs: edges carry relative
//                                      #   velocities, a node its own only near a solid (model/features.h)
//   edge_envelope = false              # messages weighted by a smooth cutoff of |d| / R (model/envelope.h)
//   pairwise_forces = false            # the pairwise decoder: antisymmetric pair forces plus gravity,
//                                      #   the node's own term gated by its nearness (model/gnn.h)
//   contact_normals = false            # pairwise: the node's own term only along the normals of the
//                                      #   walls and the solid within R (model/features.h, model/gnn.h)
//   contact_head = false               # pairwise: the node's own term from one learned scalar per wall
//                                      #   or surface within R, along its normal (model/gnn.h)
//   contact_step = "free"              # contact_head: "passive" bounds each push so that a contact
//                                      #   adds no normal speed; "inelastic" cancels a learned share
//                                      #   of the approach (an experiment that sinks; model/gnn.h)
//   contact_restitution = 1.0          # passive: the largest share of an approach a contact sends back
//   nearness_onset = 0.0               # the nearness is 1 up to this fraction of R (model/features.h)
//   sdf_gradient_stencil = 0.0         # surfsup: grad F as F's central difference at +- this (m;
//                                      #   model/sdf_features.h); 0 = the exact gradient
//   surface_particles = 2000           # gns_baseline: particles sampled on the surface mesh
//   [training]
//   steps = 60000                      # optimiser steps in all (a resumed run continues to it)
//   batch_size = 2                     # whole graphs per step (run in parallel, one per core)
//   seed = 1
//   noise_std = 3e-4                   # m per frame
//   lambda = 5.0                       # loss weight where F <= alpha
//   alpha = 0.0                        # m; 0: alpha = R
//   lid_lambda = 1.0                   # loss weight within alpha below the container's lid
//   impact_lambda = 1.0                # loss weight within alpha of a container wall, moving toward
//   impact_speed = 2.0                 #   it faster than this (m/s)
//   inward_lambda = 1.0                # where F <= alpha, the factor on the residual's component
//                                      #   into the surface (>= 1; model/inward_loss.h)
//   free_lambda = 1.0                  # loss weight of a particle touching nothing (no other node
//                                      #   within R, F > alpha, alpha from every wall)
//   rollout_steps = 1                  # S: the loss over S steps of the model's own rollout
//                                      #   (model/training.h; 1: the one-step loss)
//   rollout_near_one_step = false      # S > 1: a particle the truth brings within alpha of a solid
//                                      #   keeps the one-step term only (model/training.h)
//   initial_weights = ""               # a new run starts from this checkpoint's weights and
//                                      #   normalisation (same structure; fresh optimiser, step 0)
//   ema_decay = 0.0                    # d in [0, 1): keep the weights' moving average and write it
//                                      #   beside each checkpoint as <stem>.ema.h5 (0: off)
//   clip_norm = 0.0                    # gradient clipping (0: off)
//   validation_samples = 64
//   validate_every = 1000              # steps
//   checkpoint_every = 1000            # steps
//   curve_every = 100                  # steps averaged per point of the training curve
//   learning_rate = { initial = 1e-3, final = 1e-5, decay = 0.1, decay_steps = 30000 }
//   [output]
//   checkpoint = "results/models/surfsup-small.h5"   # the curves go beside it as <stem>.png
#include <cstdint>
#include <filesystem>
#include <string>

#include "model/features.h"
#include "model/gnn.h"
#include "model/training.h"

namespace surfsup::apps {

struct Recipe {
  std::string text;  // the file as read (kept in the checkpoint)
  std::filesystem::path dataset;
  int train_scenes = -1, valid_scenes = -1;
  model::FeatureMode mode = model::FeatureMode::kSurfsup;
  model::GnnConfig gnn;
  model::FeatureConfig features;
  int surface_particles = 0;
  model::TrainingSettings settings;
  std::int64_t steps = 0;
  std::int64_t validate_every = 1000, checkpoint_every = 1000, curve_every = 100;
  std::filesystem::path checkpoint;
  std::filesystem::path initial_weights;  // empty: a fresh initialisation
};

// Reads and checks a recipe. Throws Error naming file:line:column and the key for an unknown key, a
// missing one, a value out of range or a combination that does not work; reads no other file.
Recipe parse_recipe(const std::filesystem::path& path);

}  // namespace surfsup::apps
