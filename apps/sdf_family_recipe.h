#pragma once
// The recipe of a neural SDF shape family (problems/sdf/*.toml), read with located errors: where
// its shapes come from, how they are placed, and how they are sampled (`surfsup sdf-samples`).
//
//   [family]
//   name = "chairs"
//   samples = "data/sdf/chairs"        # folder for the samples (not committed; relative to the
//                                      #   working directory)
//   [source]                           # Sweet Home 3D furniture libraries (io/furniture_catalog.h)
//   libraries = ["/usr/share/sweethome3d/furniture/BlendSwap-CC-0.sh3f", ...]
//   include = ["chair", "stool"]       # a piece is taken if its name contains one of these
//   exclude = ["wheelchair"]           #   and none of these (case-insensitive substrings)
//   [placement]
//   max_size = [0.8, 0.8, 1.2]         # m: a larger piece is scaled down, uniformly, to fit
//   held_out = 8                       # every k-th piece (in library, then catalogue order) is
//                                      #   held out of training (0: none)
//   [samples]                          # sdf/shape_samples.h
//   near = 40000
//   volume = 10000
//   surface = 10000
//   near_sigma = 0.005                 # m
//   far_sigma = 0.05                   # m
//   padding = 0.05                     # m
//   min_thickness = 0.015              # m: thinner parts are thickened to it (0, the default: none)
//   domain = 10000                     # points uniform in the family's cube (the network's box:
//                                      #   family_cube of all placed pieces; 0, the default: none)
//   seed = 1
//   [network]                          # the DeepSDF family (sdf/deep_sdf.h), `surfsup train-sdf`
//   width = 128
//   depth = 4
//   code_dim = 32
//   omega = 30.0                       # first and hidden layers
//   [training]                         # sdf/deep_sdf_fit.h
//   steps = 20000
//   shapes_per_batch = 8
//   points_per_shape = 1024
//   clamp = 0.1                        # m
//   code_reg = 1e-4
//   code_init_std = 0.01
//   learning_rate = { initial = 5e-4, final = 1e-5, decay = 0.1 }   # decay over `steps`
//   seed = 1
//   checkpoint_every = 250             # steps
//   reconstruction_steps = 800         # held-out shapes: Adam steps on the code alone
//   reconstruction_lr = 5e-3
//   [output]
//   family = "results/sdf/chairs/chairs.h5"   # the trained family (with its optimiser state)
//   report = "results/sdf/chairs"             # README.md, report.json and pictures
//   report_resolution = 96                    # marching-cubes cells along the family's box for
//                                             #   the reconstructions' Chamfer distances
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "sdf/deep_sdf_fit.h"
#include "sdf/shape_samples.h"

namespace surfsup::apps {

struct SdfFamilyRecipe {
  std::string name;
  std::filesystem::path samples;
  std::vector<std::filesystem::path> libraries;
  std::vector<std::string> include, exclude;  // lower case
  Eigen::Vector3d max_size = Eigen::Vector3d::Constant(1.0);
  int held_out = 0;
  sdf::ShapeSampleSettings sampling;
  // train-sdf (defaults as above when the sections are absent)
  sdf::DeepSdfFitSettings fit;
  int checkpoint_every = 250;
  int reconstruction_steps = 800;
  double reconstruction_lr = 5e-3;
  std::filesystem::path family_file, report_dir;  // empty: [output] absent (train-sdf refuses)
  int report_resolution = 96;
};

// Throws Error naming file:line:column and the key for an unknown or missing key, or a value out
// of range. Does not open the libraries.
SdfFamilyRecipe parse_sdf_family_recipe(const std::filesystem::path& path);

// Whether a piece named `name` is selected (include and exclude are lower case).
bool selects(const SdfFamilyRecipe& r, const std::string& name);

}  // namespace surfsup::apps
