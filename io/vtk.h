#pragma once
// VTK XML PolyData (.vtp) and ParaView collections (.pvd).
//
// .vtp files are VTKFile version 1.0, little endian, header_type UInt64, every DataArray
// format="binary" (base64 of a UInt64 byte count followed by the raw values, uncompressed).
// Points are Float64 or Float32 as given; cells are Int64 connectivity/offsets; point data is
// Float32. Every file is written atomically (temporary + rename); an existing one is replaced.
#include <Eigen/Core>
#include <filesystem>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "io/mesh.h"

namespace surfsup::io {

using RowMatrixX3f = Eigen::Matrix<float, Eigen::Dynamic, 3, Eigen::RowMajor>;

// Named per-point arrays. Each array has one row per point; names must be non-empty.
struct PointData {
  std::vector<std::pair<std::string, Eigen::VectorXf>> scalars;  // N values each
  std::vector<std::pair<std::string, RowMatrixX3f>> vectors;     // N x 3 each
};

// N points, each its own vertex cell (Verts), e.g. fluid particles. Error if an array of
// `point_data` does not have N rows.
void write_vtp_points(const std::filesystem::path& path, const RowMatrixX3d& positions,
                      const PointData& point_data = {});
void write_vtp_points(const std::filesystem::path& path, const RowMatrixX3f& positions,
                      const PointData& point_data = {});
// Any other N x 3 float or double matrix or expression (evaluated to one of the above).
template <class Derived>
void write_vtp_points(const std::filesystem::path& path, const Eigen::MatrixBase<Derived>& positions,
                      const PointData& point_data = {}) {
  using Scalar = typename Derived::Scalar;
  static_assert(std::is_same_v<Scalar, float> || std::is_same_v<Scalar, double>, "positions are float or double");
  using Plain = Eigen::Matrix<Scalar, Eigen::Dynamic, 3, Eigen::RowMajor>;
  write_vtp_points(path, Plain(positions), point_data);
}

// A triangle mesh as Polys (Float64 points); point data has one row per mesh vertex.
void write_vtp_mesh(const std::filesystem::path& path, const TriangleMesh& mesh,
                    const PointData& point_data = {});

// A time series: (time in s, file name relative to the .pvd's folder) per entry, in order.
void write_pvd(const std::filesystem::path& path, const std::vector<std::pair<double, std::string>>& frames);

}  // namespace surfsup::io
