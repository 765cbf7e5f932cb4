#pragma once
// Fixed-radius neighbour search on a uniform grid (cell edge = search radius) built by a
// counting sort, producing flat (CSR) neighbour lists that the solver reuses across iterations.
//
// Determinism: the cell sort is stable in particle index, cells are visited in a fixed order
// (dz, dy, dx from -1 to 1), so each particle's list is the same for any thread count. A
// particle's own index is not in its list. Lists hold every j != i with |x_i - x_j| < radius.
#include <Eigen/Core>
#include <cstdint>
#include <vector>

namespace surfsup::sph {

using Positions = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>;

class NeighborSearch {
 public:
  explicit NeighborSearch(double radius);

  // Rebuilds the lists for `x` (N x 3). Thread-parallel over particles.
  void update(const Positions& x);

  double radius() const { return radius_; }
  int num_particles() const { return static_cast<int>(offsets_.size()) - 1; }
  // Neighbours of i are indices()[offsets()[i] .. offsets()[i + 1]).
  const std::vector<std::int64_t>& offsets() const { return offsets_; }
  const std::vector<int>& indices() const { return indices_; }
  int count(int i) const { return static_cast<int>(offsets_[i + 1] - offsets_[i]); }

 private:
  double radius_;
  std::vector<std::int64_t> cell_of_;      // per particle
  std::vector<std::int64_t> cell_start_;   // per cell + 1
  std::vector<int> sorted_;                // particle indices in cell order
  std::vector<std::int64_t> offsets_{0};
  std::vector<int> indices_;
};

}  // namespace surfsup::sph
