#pragma once
// Still a member of the family? (issue "DeepSDF latent-code design", item 5.) For a design
// surface with one DeepSDF node: its code's nearest training shapes in code space, beside how far
// apart the family's own training codes lie, so a reader can tell a designed code that sits among
// the training chairs from one that has wandered off where the decoder was never taught.
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "sdf/deep_sdf.h"

namespace surfsup::design {

struct CodeNeighbours {
  std::vector<std::pair<std::string, double>> nearest;  // training shapes, nearest first, with |z - z_i|
  double norm = 0.0;                                    // |z|
};

struct FamilySpread {
  int shapes = 0;
  double nearest_median = 0.0;  // median over training codes of the distance to the nearest other one
  double nearest_max = 0.0;     // and the largest such distance
  double rms_radius = 0.0;      // rms distance of the training codes from their mean
  double code_sigma = 0.0;      // the family's per-entry spread (its prior's sigma)
};

// The k nearest training shapes of code z (k clamped to the family's size).
CodeNeighbours code_neighbours(const sdf::DeepSdfFamily& family, const Eigen::VectorXd& z, int k);
// The spread of the family's training codes. Error if it has fewer than 2.
FamilySpread family_spread(const sdf::DeepSdfFamily& family);

}  // namespace surfsup::design
