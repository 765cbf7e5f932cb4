#pragma once
// Radius graph (DESIGN.md, model/): an edge sender -> receiver for every ordered pair of particles
// with |p_sender - p_receiver| <= R, self-edges included. Edges are sorted by receiver, then by
// sender, so a receiver's incoming edges are one contiguous run (the CSR the message aggregation
// walks) and the order never depends on the thread count.
//
// Neighbour test: d2 <= R * R in double, d2 = dx^2 + dy^2 + dz^2 summed in that order with
// d = p_j - p_i. Negation and squaring are exact, so the test is symmetric bit for bit: (i, j) is
// an edge iff (j, i) is, and a pair at exactly R (d2 == R * R) is a neighbour.
//
// Search: a uniform grid of cells slightly wider than R (1 + 1e-6), so every pair within R lies in
// the same or adjacent cells despite rounding in the cell coordinates; particles are counting-
// sorted by cell and each receiver scans its 27 cells. Scattered inputs whose bounding box would
// need more than max(8 N, 2^16) cells get wider cells (still correct, only more candidates).
// Receivers are split into contiguous chunks over OpenMP threads and the chunks concatenated.
#include <cstdint>
#include <limits>
#include <string_view>
#include <vector>

#include <Eigen/Core>

namespace surfsup::model {

// Particle positions, N x 3 row-major, metres (the same type as sdf::Points).
using Positions = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>;

struct Graph {
  std::int32_t num_nodes = 0;
  std::vector<std::int32_t> senders;    // E
  std::vector<std::int32_t> receivers;  // E, non-decreasing; senders ascending within a receiver
  Eigen::Index num_edges() const { return static_cast<Eigen::Index>(senders.size()); }
  bool operator==(const Graph&) const = default;
};

// Builds radius graphs, keeping its cell lists between calls (no allocation once warm).
class RadiusGraphBuilder {
 public:
  // Overwrites graph, reusing its vectors' capacity. Particles from first_static on are static
  // (the GNS baseline's kinematic surface particles, placed after the fluid): a pair of two
  // static particles, a static particle's self-pair included, is never an edge, as its features
  // would be constant. Throws Error if radius is not positive and finite, a position is not
  // finite, or N or the edge count exceeds the int32 range.
  void build(const Positions& positions, double radius, Graph& graph,
             std::int32_t first_static = std::numeric_limits<std::int32_t>::max());

 private:
  std::vector<std::int32_t> cell_of_;     // N: linear cell id of each particle
  std::vector<std::int32_t> cell_start_;  // cells + 1: CSR offsets into by_cell_
  std::vector<std::int32_t> by_cell_;     // N: particle ids sorted by cell, ascending within one
  std::vector<std::int64_t> offsets_;     // N + 1: first edge of each receiver
};

// One-off form of RadiusGraphBuilder::build.
Graph radius_graph(const Positions& positions, double radius);

// Throws Error naming `who` unless graph has num_nodes nodes, as many senders as receivers, and
// every index in [0, num_nodes). Order is not checked.
void check_graph(const Graph& graph, Eigen::Index num_nodes, std::string_view who);

// Incoming edges of each node (its self-edge included, where the graph has one); overwrites
// degree with graph.num_nodes counts, reusing its capacity.
void in_degrees(const Graph& graph, std::vector<std::int32_t>& degree);

}  // namespace surfsup::model
