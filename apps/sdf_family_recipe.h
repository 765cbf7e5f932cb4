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
//   seed = 1
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "sdf/shape_samples.h"

namespace surfsup::apps {

struct SdfFamilyRecipe {
  std::filesystem::path file;
  std::string name;
  std::filesystem::path samples;
  std::vector<std::filesystem::path> libraries;
  std::vector<std::string> include, exclude;  // lower case
  Eigen::Vector3d max_size = Eigen::Vector3d::Constant(1.0);
  int held_out = 0;
  sdf::ShapeSampleSettings sampling;
};

// Throws Error naming file:line:column and the key for an unknown or missing key, or a value out
// of range. Does not open the libraries.
SdfFamilyRecipe parse_sdf_family_recipe(const std::filesystem::path& path);

// Whether a piece named `name` is selected (include and exclude are lower case).
bool selects(const SdfFamilyRecipe& r, const std::string& name);

}  // namespace surfsup::apps
