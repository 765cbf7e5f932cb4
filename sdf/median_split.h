#pragma once
// The split of the triangle trees (sdf/mesh_distance.h, sdf/winding_number.h): reorders
// order[first, first + count) so that its first count / 2 entries hold the smaller centroids along
// the longest axis of their centroids' box (ties by index, so the tree does not depend on the
// standard library's nth_element), and returns count / 2.
#include <algorithm>
#include <limits>
#include <vector>

#include <Eigen/Core>

namespace surfsup::sdf {

inline int median_split(std::vector<int>& order, const std::vector<Eigen::Vector3d>& centroids, int first, int count) {
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
  for (int i = first; i < first + count; ++i) {
    const Eigen::Vector3d& c = centroids[static_cast<std::size_t>(order[static_cast<std::size_t>(i)])];
    lo = lo.cwiseMin(c);
    hi = hi.cwiseMax(c);
  }
  int axis = 0;
  (hi - lo).maxCoeff(&axis);
  const int half = count / 2;
  const auto begin = order.begin() + first;
  std::nth_element(begin, begin + half, begin + count, [&](int a, int b) {
    const double ca = centroids[static_cast<std::size_t>(a)](axis), cb = centroids[static_cast<std::size_t>(b)](axis);
    return ca < cb || (ca == cb && a < b);
  });
  return half;
}

}  // namespace surfsup::sdf
