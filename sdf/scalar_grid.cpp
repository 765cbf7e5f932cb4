#include "sdf/scalar_grid.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"

namespace surfsup::sdf {

void ScalarGrid::check(const char* what) const {
  if ((dims.array() < 2).any())
    fail("{}: grid dims ({}, {}, {}) must be at least 2 per axis", what, dims.x(), dims.y(), dims.z());
  if (!(spacing > 0.0) || !std::isfinite(spacing)) fail("{}: grid spacing {} must be positive and finite", what, spacing);
  if (!origin.allFinite()) fail("{}: grid origin is not finite", what);
  if (values.size() != num_nodes())
    fail("{}: grid has {} values, dims ({}, {}, {}) need {}", what, values.size(), dims.x(), dims.y(), dims.z(),
         num_nodes());
}

ScalarGrid grid_layout(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, double spacing) {
  if (!lo.allFinite() || !hi.allFinite()) fail("grid box is not finite");
  if ((hi.array() < lo.array()).any())
    fail("grid box is inverted: lo ({}, {}, {}) > hi ({}, {}, {}) on some axis", lo.x(), lo.y(), lo.z(), hi.x(),
         hi.y(), hi.z());
  if (!(spacing > 0.0) || !std::isfinite(spacing)) fail("grid spacing {} must be positive and finite", spacing);
  ScalarGrid g;
  g.spacing = spacing;
  double nodes = 1.0;
  Eigen::Vector3d centre = 0.5 * (lo + hi);
  for (int a = 0; a < 3; ++a) {
    // A tiny relative tolerance so that an exact multiple of the spacing does not get an extra cell.
    const double cells = std::max(1.0, std::ceil((hi(a) - lo(a)) / spacing * (1.0 - 1e-12)));
    nodes *= cells + 1.0;
    if (cells > 2e9 || nodes > 2147483647.0)
      fail("grid of spacing {} over box side {} has too many nodes", spacing, hi(a) - lo(a));
    g.dims(a) = static_cast<int>(cells) + 1;
    g.origin(a) = centre(a) - 0.5 * cells * spacing;
  }
  g.values = Eigen::VectorXd::Zero(g.num_nodes());
  return g;
}

void node_positions(const ScalarGrid& g, Eigen::Index first, Eigen::Index count, Points& out) {
  out.resize(count, 3);
  const Eigen::Index nx = g.dims.x(), ny = g.dims.y();
  for (Eigen::Index r = 0; r < count; ++r) {
    const Eigen::Index n = first + r;
    const Eigen::Index i = n % nx, j = (n / nx) % ny, k = n / (nx * ny);
    out(r, 0) = g.origin.x() + g.spacing * static_cast<double>(i);
    out(r, 1) = g.origin.y() + g.spacing * static_cast<double>(j);
    out(r, 2) = g.origin.z() + g.spacing * static_cast<double>(k);
  }
}

ScalarGrid sample_grid(const Sdf& f, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, int resolution) {
  if (resolution < 1) fail("sample_grid: resolution {} must be at least 1", resolution);
  const double longest = (hi - lo).maxCoeff();
  if (!(longest > 0.0)) fail("sample_grid: the box [lo, hi] is empty");
  ScalarGrid g = grid_layout(lo, hi, longest / resolution);
  sample_values(f, g);
  return g;
}

void sample_values(const std::function<void(const Points&, Eigen::VectorXd&)>& field, ScalarGrid& g) {
  g.values.resize(g.num_nodes());
  constexpr Eigen::Index kBatch = 1 << 16;
  Points p;
  Eigen::VectorXd v;
  for (Eigen::Index first = 0; first < g.num_nodes(); first += kBatch) {
    const Eigen::Index count = std::min(kBatch, g.num_nodes() - first);
    node_positions(g, first, count, p);
    field(p, v);
    g.values.segment(first, count) = v;
  }
}

void sample_values(const Sdf& f, ScalarGrid& g) {
  sample_values([&f](const Points& p, Eigen::VectorXd& v) { f.values(p, v); }, g);
}

}  // namespace surfsup::sdf
