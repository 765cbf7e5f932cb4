#include "io/vtk.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <string_view>
#include <type_traits>

#include "core/atomic_path.h"
#include "core/error.h"
#include "io/mesh_io.h"

namespace surfsup::io {
namespace fs = std::filesystem;

static_assert(std::endian::native == std::endian::little, "VTK files are written as LittleEndian");

namespace {

std::string base64(std::string_view bytes) {
  static constexpr char kAlphabet[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  for (std::size_t i = 0; i < bytes.size(); i += 3) {
    const std::size_t n = std::min<std::size_t>(3, bytes.size() - i);
    std::uint32_t word = 0;
    for (std::size_t k = 0; k < 3; ++k)
      word = (word << 8) | (k < n ? static_cast<unsigned char>(bytes[i + k]) : 0u);
    for (std::size_t k = 0; k < 4; ++k) out += k <= n ? kAlphabet[(word >> (18 - 6 * k)) & 63] : '=';
  }
  return out;
}

std::string xml_escape(std::string_view s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      case '\'': out += "&apos;"; break;
      default: out += c;
    }
  }
  return out;
}

template <class T>
constexpr const char* vtk_type() {
  if constexpr (std::is_same_v<T, float>) return "Float32";
  else if constexpr (std::is_same_v<T, double>) return "Float64";
  else if constexpr (std::is_same_v<T, std::int64_t>) return "Int64";
  else static_assert(sizeof(T) == 0, "unsupported VTK type");
}

// One binary DataArray element: base64 of [UInt64 byte count][values].
template <class T>
std::string data_array(std::string_view name_attr, int components, const T* values, std::size_t count) {
  const std::uint64_t size = count * sizeof(T);
  std::string raw(sizeof(size) + size, '\0');
  std::memcpy(raw.data(), &size, sizeof(size));
  if (size > 0) std::memcpy(raw.data() + sizeof(size), values, size);
  return fmt::format("        <DataArray type=\"{}\"{} NumberOfComponents=\"{}\" format=\"binary\">{}</DataArray>\n",
                     vtk_type<T>(), name_attr, components, base64(raw));
}

std::string name_attr(const std::string& name) { return fmt::format(" Name=\"{}\"", xml_escape(name)); }

std::string point_data_xml(const PointData& data, Eigen::Index n, const std::string& where) {
  if (data.scalars.empty() && data.vectors.empty()) return {};
  std::string xml = "      <PointData>\n";
  for (const auto& [name, values] : data.scalars) {
    if (name.empty()) fail("{}: a point-data array has an empty name", where);
    if (values.size() != n) fail("{}: point data '{}' has {} values, expected {} (one per point)", where, name, values.size(), n);
    xml += data_array(name_attr(name), 1, values.data(), static_cast<std::size_t>(n));
  }
  for (const auto& [name, values] : data.vectors) {
    if (name.empty()) fail("{}: a point-data array has an empty name", where);
    if (values.rows() != n) fail("{}: point data '{}' has {} rows, expected {} (one per point)", where, name, values.rows(), n);
    xml += data_array(name_attr(name), 3, values.data(), static_cast<std::size_t>(3 * n));
  }
  return xml + "      </PointData>\n";
}

// Writes one PolyData piece whose cells (all of kind `cell_tag`: "Verts" or "Polys") are given by
// VTK connectivity and offsets.
template <class Scalar>
void write_polydata(const fs::path& path, const Scalar* points, Eigen::Index n, std::string_view cell_tag,
                    const std::vector<std::int64_t>& connectivity, const std::vector<std::int64_t>& offsets,
                    const PointData& data) {
  const std::string where = path.string();
  const std::size_t cells = offsets.size();
  std::string xml =
      "<?xml version=\"1.0\"?>\n"
      "<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n"
      "  <PolyData>\n";
  xml += fmt::format(
      "    <Piece NumberOfPoints=\"{}\" NumberOfVerts=\"{}\" NumberOfLines=\"0\" NumberOfStrips=\"0\" "
      "NumberOfPolys=\"{}\">\n",
      n, cell_tag == "Verts" ? cells : 0, cell_tag == "Polys" ? cells : 0);
  xml += point_data_xml(data, n, where);
  xml += "      <Points>\n";
  xml += data_array("", 3, points, static_cast<std::size_t>(3 * n));
  xml += fmt::format("      </Points>\n      <{}>\n", cell_tag);
  xml += data_array(" Name=\"connectivity\"", 1, connectivity.data(), connectivity.size());
  xml += data_array(" Name=\"offsets\"", 1, offsets.data(), offsets.size());
  xml += fmt::format("      </{}>\n    </Piece>\n  </PolyData>\n</VTKFile>\n", cell_tag);
  write_file_atomic(path, xml);
}

template <class Scalar>
void write_points(const fs::path& path, const Eigen::Matrix<Scalar, Eigen::Dynamic, 3, Eigen::RowMajor>& positions,
                  const PointData& data) {
  const Eigen::Index n = positions.rows();
  std::vector<std::int64_t> connectivity(static_cast<std::size_t>(n)), offsets(static_cast<std::size_t>(n));
  for (std::int64_t i = 0; i < n; ++i) {
    connectivity[static_cast<std::size_t>(i)] = i;
    offsets[static_cast<std::size_t>(i)] = i + 1;
  }
  write_polydata(path, positions.data(), n, "Verts", connectivity, offsets, data);
}

}  // namespace

void write_vtp_points(const fs::path& path, const RowMatrixX3d& positions, const PointData& point_data) {
  write_points(path, positions, point_data);
}

void write_vtp_points(const fs::path& path, const RowMatrixX3f& positions, const PointData& point_data) {
  write_points(path, positions, point_data);
}

void write_vtp_mesh(const fs::path& path, const TriangleMesh& mesh, const PointData& point_data) {
  check_mesh(mesh, path.string());
  const auto faces = static_cast<std::size_t>(mesh.faces.rows());
  std::vector<std::int64_t> connectivity(mesh.faces.data(), mesh.faces.data() + 3 * faces), offsets(faces);
  for (std::size_t f = 0; f < faces; ++f) offsets[f] = 3 * static_cast<std::int64_t>(f + 1);
  write_polydata(path, mesh.vertices.data(), mesh.vertices.rows(), "Polys", connectivity, offsets, point_data);
}

void write_pvd(const fs::path& path, const std::vector<std::pair<double, std::string>>& frames) {
  std::string xml =
      "<?xml version=\"1.0\"?>\n"
      "<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n"
      "  <Collection>\n";
  for (const auto& [time, file] : frames) {
    if (!std::isfinite(time)) fail("{}: time {} of '{}' is not finite", path.string(), time, file);
    xml += fmt::format("    <DataSet timestep=\"{}\" group=\"\" part=\"0\" file=\"{}\"/>\n", time, xml_escape(file));
  }
  xml += "  </Collection>\n</VTKFile>\n";
  write_file_atomic(path, xml);
}

}  // namespace surfsup::io
