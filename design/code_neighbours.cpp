#include "design/code_neighbours.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"

namespace surfsup::design {

CodeNeighbours code_neighbours(const sdf::DeepSdfFamily& family, const Eigen::VectorXd& z, int k) {
  CodeNeighbours out;
  out.norm = z.norm();
  for (const auto& [i, d] : family.nearest(z, std::min<int>(k, static_cast<int>(family.codes.rows()))))
    out.nearest.emplace_back(family.names[static_cast<std::size_t>(i)], d);
  return out;
}

FamilySpread family_spread(const sdf::DeepSdfFamily& family) {
  const Eigen::Index n = family.codes.rows();
  if (n < 2) fail("family_spread: the family '{}' has {} training codes, at least 2 are needed", family.family, n);
  FamilySpread s;
  s.shapes = static_cast<int>(n);
  s.code_sigma = family.code_sigma;
  std::vector<double> nearest(static_cast<std::size_t>(n), std::numeric_limits<double>::infinity());
  for (Eigen::Index i = 0; i < n; ++i)
    for (Eigen::Index j = 0; j < n; ++j)
      if (i != j) nearest[static_cast<std::size_t>(i)] = std::min(nearest[static_cast<std::size_t>(i)], (family.codes.row(i) - family.codes.row(j)).norm());
  s.nearest_max = *std::max_element(nearest.begin(), nearest.end());
  std::nth_element(nearest.begin(), nearest.begin() + n / 2, nearest.end());
  s.nearest_median = nearest[static_cast<std::size_t>(n / 2)];
  const Eigen::RowVectorXd mean = family.codes.colwise().mean();
  s.rms_radius = std::sqrt((family.codes.rowwise() - mean).rowwise().squaredNorm().mean());
  return s;
}

}  // namespace surfsup::design
