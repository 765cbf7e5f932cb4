#pragma once
// ScalarGrid: values of a scalar field on a regular grid of nodes with cubic cells (DESIGN.md, sdf/).
// Used for sampled SDFs (marching cubes input) and grid SDFs (signed distances from a mesh).
//
// Node (i, j, k), 0 <= i < dims.x() etc., sits at origin + spacing * (i, j, k) (metres).
// values has dims.prod() entries, x fastest: index = i + nx * (j + ny * k).
#include <functional>

#include <Eigen/Core>

#include "sdf/sdf.h"

namespace surfsup::sdf {

struct ScalarGrid {
  Eigen::Vector3i dims = Eigen::Vector3i::Zero();     // nodes per axis (nx, ny, nz), each >= 2 when valid
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();   // position of node (0, 0, 0), metres
  double spacing = 0.0;                               // cell edge length, metres (> 0)
  Eigen::VectorXd values;                             // dims.prod() node values

  Eigen::Index num_nodes() const {
    return static_cast<Eigen::Index>(dims.x()) * dims.y() * dims.z();
  }
  Eigen::Index index(int i, int j, int k) const {
    return i + static_cast<Eigen::Index>(dims.x()) * (j + static_cast<Eigen::Index>(dims.y()) * k);
  }
  double at(int i, int j, int k) const { return values(index(i, j, k)); }
  Eigen::Vector3d node(int i, int j, int k) const {
    return origin + spacing * Eigen::Vector3d(i, j, k);
  }
  // Far corner of the grid box (the node dims - 1).
  Eigen::Vector3d upper() const { return origin + spacing * (dims - Eigen::Vector3i::Ones()).cast<double>(); }
  // Throws Error (prefixed by `what`) unless dims >= 2 per axis, spacing > 0 and finite,
  // origin finite and values.size() == num_nodes().
  void check(const char* what) const;
};

// A grid (values all zero) of cubic cells of edge `spacing` whose box contains [lo, hi] and is
// centred on it: cells per axis = max(1, ceil((hi - lo) / spacing)). Throws Error if lo > hi on
// some axis, spacing <= 0 or the grid would exceed 2^31 nodes.
ScalarGrid grid_layout(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, double spacing);

// Positions of nodes [first, first + count) in index order: count x 3, metres.
void node_positions(const ScalarGrid& g, Eigen::Index first, Eigen::Index count, Points& out);

// Fills g.values (resized to g.num_nodes()) with field(points, out) evaluated on batches of
// nodes (points: count x 3; out: resized by field to count).
void sample_values(const std::function<void(const Points&, Eigen::VectorXd&)>& field, ScalarGrid& g);
// Fills g.values (resized to g.num_nodes()) with f at every node of g, in batches of nodes
// (f.values runs each batch in parallel).
void sample_values(const Sdf& f, ScalarGrid& g);

// Samples f.values on every node of grid_layout(lo, hi, spacing) with spacing =
// (longest side of [lo, hi]) / resolution (so `resolution` cells along the longest side; cubic
// cells). Evaluates in batches of nodes (f.values runs each batch in parallel).
// Throws Error if resolution < 1 or the box is empty or inverted.
ScalarGrid sample_grid(const Sdf& f, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, int resolution);

}  // namespace surfsup::sdf
