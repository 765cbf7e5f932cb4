#pragma once
// TriangleMesh: the one mesh type of surfsup (marching cubes output, STL/OBJ/PLY I/O, grid SDFs).
#include <Eigen/Core>

namespace surfsup::io {

using RowMatrixX3d = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>;
using RowMatrixX3i = Eigen::Matrix<int, Eigen::Dynamic, 3, Eigen::RowMajor>;

struct TriangleMesh {
  RowMatrixX3d vertices;  // V x 3, metres
  RowMatrixX3i faces;     // F x 3 vertex indices, counter-clockwise seen from outside (normal points out)
};

}  // namespace surfsup::io
