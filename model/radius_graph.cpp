#include "model/radius_graph.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include "core/error.h"

namespace surfsup::model {
namespace {

// Cells are this much wider than R, so rounding in the cell coordinates never puts a pair within
// R two cells apart (the coordinates' own rounding is ~1e-16 relative).
constexpr double kCellSlack = 1e-6;
// Below this many particles the loops stay on one thread.
constexpr Eigen::Index kParallelMinParticles = 1024;
constexpr std::int64_t kInt32Max = std::numeric_limits<std::int32_t>::max();

struct Grid {
  Eigen::Vector3d lo;
  double inv_cell = 0;
  std::array<std::int64_t, 3> dims{};
  std::int64_t num_cells() const { return dims[0] * dims[1] * dims[2]; }
  std::array<std::int64_t, 3> coords(const Eigen::Vector3d& p) const {
    std::array<std::int64_t, 3> c{};
    for (std::size_t k = 0; k < 3; ++k) {
      const auto ek = static_cast<Eigen::Index>(k);
      c[k] = std::clamp(static_cast<std::int64_t>(std::floor((p[ek] - lo[ek]) * inv_cell)), std::int64_t{0},
                        dims[k] - 1);
    }
    return c;
  }
  std::int64_t id(std::int64_t x, std::int64_t y, std::int64_t z) const { return (x * dims[1] + y) * dims[2] + z; }
};

Grid make_grid(const Positions& p, double radius) {
  Grid g;
  if (p.rows() == 0) {
    g.lo.setZero();
    g.inv_cell = 1 / radius;
    g.dims = {1, 1, 1};
    return g;
  }
  g.lo = p.colwise().minCoeff().transpose();
  const Eigen::Vector3d extent = p.colwise().maxCoeff().transpose() - g.lo;
  if (!extent.allFinite()) fail("radius_graph: the positions span more than the double range");
  const double max_cells = std::max(8.0 * static_cast<double>(p.rows()), 65536.0);
  // Cell coordinates are (p - lo) * inv_cell: rounded, but monotone in p, which is all the
  // adjacency argument needs; the particle at the maximum lands in cell dims - 1 exactly.
  for (double cell = radius * (1 + kCellSlack);; cell *= 2) {
    g.inv_cell = 1 / cell;
    const Eigen::Array3d dims = (extent.array() * g.inv_cell).floor() + 1;
    if (dims.prod() <= max_cells) {
      for (int k = 0; k < 3; ++k) g.dims[static_cast<std::size_t>(k)] = static_cast<std::int64_t>(dims[k]);
      return g;
    }
  }
}

}  // namespace

void RadiusGraphBuilder::build(const Positions& positions, double radius, Graph& graph, std::int32_t first_static) {
  if (!(radius > 0) || !std::isfinite(radius)) fail("radius_graph: radius {} must be positive and finite", radius);
  const Eigen::Index n = positions.rows();
  if (n > kInt32Max) fail("radius_graph: {} particles exceed the int32 range", n);
  if (!positions.allFinite()) fail("radius_graph: positions contain a non-finite value");
  const Grid grid = make_grid(positions, radius);
  const double r2 = radius * radius;
  const auto un = static_cast<std::size_t>(n);

  // Counting sort of the particles by cell, stable (ids ascend within a cell): count cell c into
  // cell_start_[c + 2], prefix-sum, then place with cursor cell_start_[c + 1]++, which leaves
  // cell_start_[c] = the first slot of cell c for every c <= cells.
  cell_of_.resize(un);
  cell_start_.assign(static_cast<std::size_t>(grid.num_cells()) + 2, 0);
  for (std::size_t i = 0; i < un; ++i) {
    const auto c = grid.coords(positions.row(static_cast<Eigen::Index>(i)).transpose());
    cell_of_[i] = static_cast<std::int32_t>(grid.id(c[0], c[1], c[2]));
    ++cell_start_[static_cast<std::size_t>(cell_of_[i]) + 2];
  }
  for (std::size_t c = 1; c < cell_start_.size(); ++c) cell_start_[c] += cell_start_[c - 1];
  by_cell_.resize(un);
  for (std::size_t i = 0; i < un; ++i) {
    by_cell_[static_cast<std::size_t>(cell_start_[static_cast<std::size_t>(cell_of_[i]) + 1]++)] =
        static_cast<std::int32_t>(i);
  }

  // visit(i, f): f(j) for every neighbour j of receiver i (within R, i itself included unless
  // static; no static j for a static i), in cell order. The three cells along z are consecutive
  // ids, so each (x, y) column is one range. Ids ascend within a cell, so a static receiver scans
  // each cell only up to its first static particle.
  const auto visit = [&](std::int64_t i, auto&& f) {
    const Eigen::Vector3d pi = positions.row(i).transpose();
    const auto near = [&](std::int32_t j) {
      const double dx = positions(j, 0) - pi[0];
      const double dy = positions(j, 1) - pi[1];
      const double dz = positions(j, 2) - pi[2];
      return dx * dx + dy * dy + dz * dz <= r2;
    };
    const bool static_receiver = i >= first_static;
    const auto c = grid.coords(pi);
    const std::int64_t z0 = std::max<std::int64_t>(c[2] - 1, 0);
    const std::int64_t z1 = std::min<std::int64_t>(c[2] + 1, grid.dims[2] - 1);
    for (std::int64_t x = std::max<std::int64_t>(c[0] - 1, 0); x <= std::min(c[0] + 1, grid.dims[0] - 1); ++x) {
      for (std::int64_t y = std::max<std::int64_t>(c[1] - 1, 0); y <= std::min(c[1] + 1, grid.dims[1] - 1); ++y) {
        const auto start = [&](std::int64_t z) {
          return static_cast<std::size_t>(cell_start_[static_cast<std::size_t>(grid.id(x, y, z))]);
        };
        if (!static_receiver) {
          for (std::size_t k = start(z0); k < start(z1 + 1); ++k) {
            if (near(by_cell_[k])) f(by_cell_[k]);
          }
          continue;
        }
        for (std::int64_t z = z0; z <= z1; ++z) {
          for (std::size_t k = start(z); k < start(z + 1) && by_cell_[k] < first_static; ++k) {
            if (near(by_cell_[k])) f(by_cell_[k]);
          }
        }
      }
    }
  };

  // Pass 1: neighbour counts, then each receiver's first edge. Pass 2: write and sort senders.
  offsets_.assign(un + 1, 0);
#pragma omp parallel for schedule(static) if (n >= kParallelMinParticles)
  for (Eigen::Index i = 0; i < n; ++i) {
    std::int64_t count = 0;
    visit(i, [&](std::int32_t) { ++count; });
    offsets_[static_cast<std::size_t>(i) + 1] = count;
  }
  for (std::size_t i = 0; i < un; ++i) offsets_[i + 1] += offsets_[i];
  const std::int64_t num_edges = offsets_[un];
  if (num_edges > kInt32Max) fail("radius_graph: {} edges exceed the int32 range", num_edges);
  graph.num_nodes = static_cast<std::int32_t>(n);
  graph.senders.resize(static_cast<std::size_t>(num_edges));
  graph.receivers.resize(static_cast<std::size_t>(num_edges));
#pragma omp parallel for schedule(static) if (n >= kParallelMinParticles)
  for (Eigen::Index i = 0; i < n; ++i) {
    const auto e0 = static_cast<std::ptrdiff_t>(offsets_[static_cast<std::size_t>(i)]);
    const auto e1 = static_cast<std::ptrdiff_t>(offsets_[static_cast<std::size_t>(i) + 1]);
    std::int32_t* out = graph.senders.data() + e0;
    visit(i, [&](std::int32_t j) { *out++ = j; });
    std::sort(graph.senders.data() + e0, graph.senders.data() + e1);
    std::fill(graph.receivers.data() + e0, graph.receivers.data() + e1, static_cast<std::int32_t>(i));
  }
}

Graph radius_graph(const Positions& positions, double radius) {
  Graph graph;
  RadiusGraphBuilder().build(positions, radius, graph);
  return graph;
}

void in_degrees(const Graph& graph, std::vector<std::int32_t>& degree) {
  degree.assign(static_cast<std::size_t>(graph.num_nodes), 0);
  for (const std::int32_t r : graph.receivers) ++degree[static_cast<std::size_t>(r)];
}

void check_graph(const Graph& graph, Eigen::Index num_nodes, std::string_view who) {
  if (graph.num_nodes != num_nodes) fail("{}: graph has {} nodes, expected {}", who, graph.num_nodes, num_nodes);
  if (graph.senders.size() != graph.receivers.size()) {
    fail("{}: graph has {} senders but {} receivers", who, graph.senders.size(), graph.receivers.size());
  }
  for (std::size_t e = 0; e < graph.senders.size(); ++e) {
    const std::int32_t s = graph.senders[e];
    const std::int32_t r = graph.receivers[e];
    if (s < 0 || s >= num_nodes || r < 0 || r >= num_nodes) {
      fail("{}: edge {} ({} -> {}) has a node outside [0, {})", who, e, s, r, num_nodes);
    }
  }
}

}  // namespace surfsup::model
