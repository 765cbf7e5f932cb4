#include "sph/neighbor_search.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"

namespace surfsup::sph {

NeighborSearch::NeighborSearch(double radius) : radius_(radius) {
  if (!(radius > 0.0) || !std::isfinite(radius)) fail("neighbour search: radius {} must be positive", radius);
}

void NeighborSearch::update(const Positions& x) {
  const int n = static_cast<int>(x.rows());
  offsets_.assign(static_cast<std::size_t>(n) + 1, 0);
  indices_.clear();
  if (n == 0) return;
  if (!x.allFinite()) fail("neighbour search: non-finite particle position");
  const Eigen::Vector3d lo = x.colwise().minCoeff().transpose();
  const Eigen::Vector3d hi = x.colwise().maxCoeff().transpose();
  const double inv = 1.0 / radius_;
  Eigen::Vector3i dims;
  for (int k = 0; k < 3; ++k) dims(k) = static_cast<int>(std::floor((hi(k) - lo(k)) * inv)) + 1;
  const std::int64_t nx = dims.x(), ny = dims.y(), nz = dims.z();
  const std::int64_t num_cells = nx * ny * nz;
  if (num_cells > (std::int64_t{1} << 31)) fail("neighbour search: particles spread over too many cells ({})", num_cells);

  auto cell_coord = [&](int i, int k) {
    return std::min(static_cast<int>((x(i, k) - lo(k)) * inv), dims(k) - 1);
  };
  cell_of_.resize(static_cast<std::size_t>(n));
#pragma omp parallel for schedule(static)
  for (int i = 0; i < n; ++i)
    cell_of_[i] = cell_coord(i, 0) + nx * (cell_coord(i, 1) + ny * static_cast<std::int64_t>(cell_coord(i, 2)));

  // Counting sort (serial, stable in particle index).
  cell_start_.assign(static_cast<std::size_t>(num_cells) + 1, 0);
  for (int i = 0; i < n; ++i) ++cell_start_[cell_of_[i] + 1];
  for (std::int64_t c = 0; c < num_cells; ++c) cell_start_[c + 1] += cell_start_[c];
  sorted_.resize(static_cast<std::size_t>(n));
  {
    std::vector<std::int64_t> fill(cell_start_.begin(), cell_start_.end() - 1);
    for (int i = 0; i < n; ++i) sorted_[fill[cell_of_[i]]++] = i;
  }

  const double r2 = radius_ * radius_;
  auto visit = [&](int i, auto&& emit) {
    const std::int64_t c = cell_of_[i];
    const int cx = static_cast<int>(c % nx), cy = static_cast<int>((c / nx) % ny), cz = static_cast<int>(c / (nx * ny));
    for (int dz = -1; dz <= 1; ++dz) {
      const int z = cz + dz;
      if (z < 0 || z >= dims.z()) continue;
      for (int dy = -1; dy <= 1; ++dy) {
        const int y = cy + dy;
        if (y < 0 || y >= dims.y()) continue;
        for (int dx = -1; dx <= 1; ++dx) {
          const int xx = cx + dx;
          if (xx < 0 || xx >= dims.x()) continue;
          const std::int64_t cell = xx + nx * (y + ny * static_cast<std::int64_t>(z));
          for (std::int64_t s = cell_start_[cell]; s < cell_start_[cell + 1]; ++s) {
            const int j = sorted_[s];
            if (j == i) continue;
            if ((x.row(i) - x.row(j)).squaredNorm() < r2) emit(j);
          }
        }
      }
    }
  };
  // Pass 1: counts; prefix sum; pass 2: fill.
#pragma omp parallel for schedule(static)
  for (int i = 0; i < n; ++i) {
    std::int64_t m = 0;
    visit(i, [&](int) { ++m; });
    offsets_[i + 1] = m;
  }
  for (int i = 0; i < n; ++i) offsets_[i + 1] += offsets_[i];
  indices_.resize(static_cast<std::size_t>(offsets_[n]));
#pragma omp parallel for schedule(static)
  for (int i = 0; i < n; ++i) {
    std::int64_t p = offsets_[i];
    visit(i, [&](int j) { indices_[p++] = j; });
  }
}

}  // namespace surfsup::sph
