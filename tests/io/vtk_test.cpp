#include "io/vtk.h"

#include <gtest/gtest.h>

#include <cstdint>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "core/atomic_path.h"
#include "tests/io/test_util.h"

namespace surfsup::io {
namespace {

namespace fs = std::filesystem;
using testing::expect_error;
using testing::TempDir;

std::string base64_decode(const std::string& text) {
  static const std::string kAlphabet = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  std::uint32_t word = 0;
  int bits = 0;
  for (char c : text) {
    if (c == '=') break;
    const std::size_t v = kAlphabet.find(c);
    EXPECT_NE(v, std::string::npos) << "not base64: " << c;
    word = (word << 6) | static_cast<std::uint32_t>(v);
    bits += 6;
    if (bits >= 8) {
      bits -= 8;
      out += static_cast<char>((word >> bits) & 0xff);
    }
  }
  return out;
}

std::size_t count(const std::string& s, const std::string& what) {
  std::size_t n = 0;
  for (std::size_t p = s.find(what); p != std::string::npos; p = s.find(what, p + 1)) ++n;
  return n;
}

// The values of the DataArray whose opening tag contains `key` (e.g. Name="offsets"), after
// checking its UInt64 byte-count header.
template <class T>
std::vector<T> array_values(const std::string& xml, const std::string& key) {
  const std::size_t tag = xml.find(key);
  EXPECT_NE(tag, std::string::npos) << key;
  if (tag == std::string::npos) return {};
  const std::size_t start = xml.find('>', tag) + 1;
  const std::string raw = base64_decode(xml.substr(start, xml.find('<', start) - start));
  std::uint64_t size = 0;
  std::memcpy(&size, raw.data(), sizeof(size));
  EXPECT_EQ(size, raw.size() - sizeof(size)) << key;
  std::vector<T> values((raw.size() - sizeof(size)) / sizeof(T));
  if (!values.empty()) std::memcpy(values.data(), raw.data() + sizeof(size), values.size() * sizeof(T));
  return values;
}

void expect_well_formed_polydata(const std::string& xml) {
  EXPECT_EQ(xml.rfind("<?xml version=\"1.0\"?>\n<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\" "
                      "header_type=\"UInt64\">",
                      0),
            0u);
  for (const char* tag : {"VTKFile", "PolyData", "Piece", "Points", "DataArray"})
    EXPECT_EQ(count(xml, fmt::format("<{}", tag)), count(xml, fmt::format("</{}>", tag))) << tag;
  EXPECT_EQ(xml.substr(xml.size() - 11), "</VTKFile>\n");
}

TEST(Vtk, PointsWithPointData) {
  TempDir dir;
  RowMatrixX3f x(4, 3);
  x << 0, 0, 0, 1, 0, 0, 0, 1, 0, 0.25f, 0.5f, 2;
  PointData data;
  data.scalars.emplace_back("density", Eigen::Vector4f(1000, 1001, 999, 998.5f));
  data.vectors.emplace_back("velocity <m/s>", RowMatrixX3f::Constant(4, 3, -1.5f));
  write_vtp_points(dir / "p.vtp", x, data);
  const std::string xml = read_file(dir / "p.vtp");
  expect_well_formed_polydata(xml);
  EXPECT_NE(xml.find("NumberOfPoints=\"4\" NumberOfVerts=\"4\""), std::string::npos);
  EXPECT_NE(xml.find("Name=\"velocity &lt;m/s&gt;\" NumberOfComponents=\"3\""), std::string::npos);
  EXPECT_EQ(array_values<float>(xml, "type=\"Float32\" NumberOfComponents=\"3\""),
            std::vector<float>(x.data(), x.data() + 12));
  EXPECT_EQ(array_values<float>(xml, "Name=\"density\""), (std::vector<float>{1000, 1001, 999, 998.5f}));
  EXPECT_EQ(array_values<float>(xml, "Name=\"velocity"), std::vector<float>(12, -1.5f));
  EXPECT_EQ(array_values<std::int64_t>(xml, "Name=\"connectivity\""), (std::vector<std::int64_t>{0, 1, 2, 3}));
  EXPECT_EQ(array_values<std::int64_t>(xml, "Name=\"offsets\""), (std::vector<std::int64_t>{1, 2, 3, 4}));
}

TEST(Vtk, DoublePointsAndEmptySet) {
  TempDir dir;
  const RowMatrixX3d x = (RowMatrixX3d(2, 3) << 0.1, 0.2, 0.3, 0.4, 0.5, 0.6).finished();
  write_vtp_points(dir / "d.vtp", x);
  const std::string xml = read_file(dir / "d.vtp");
  expect_well_formed_polydata(xml);
  EXPECT_EQ(count(xml, "<PointData"), 0u);
  EXPECT_EQ(array_values<double>(xml, "type=\"Float64\""), (std::vector<double>{0.1, 0.2, 0.3, 0.4, 0.5, 0.6}));

  write_vtp_points(dir / "e.vtp", RowMatrixX3d(0, 3));
  const std::string empty = read_file(dir / "e.vtp");
  expect_well_formed_polydata(empty);
  EXPECT_NE(empty.find("NumberOfPoints=\"0\""), std::string::npos);
  EXPECT_TRUE(array_values<std::int64_t>(empty, "Name=\"offsets\"").empty());
}

TEST(Vtk, MeshAsPolys) {
  TempDir dir;
  TriangleMesh m;
  m.vertices = (RowMatrixX3d(4, 3) << 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1).finished();
  m.faces = (RowMatrixX3i(4, 3) << 0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3).finished();
  PointData data;
  data.scalars.emplace_back("id", Eigen::Vector4f(0, 1, 2, 3));
  write_vtp_mesh(dir / "m.vtp", m, data);
  const std::string xml = read_file(dir / "m.vtp");
  expect_well_formed_polydata(xml);
  EXPECT_NE(xml.find("NumberOfPoints=\"4\" NumberOfVerts=\"0\""), std::string::npos);
  EXPECT_NE(xml.find("NumberOfPolys=\"4\""), std::string::npos);
  EXPECT_EQ(count(xml, "<Polys>"), 1u);
  EXPECT_EQ(array_values<std::int64_t>(xml, "Name=\"connectivity\""),
            (std::vector<std::int64_t>{0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3}));
  EXPECT_EQ(array_values<std::int64_t>(xml, "Name=\"offsets\""), (std::vector<std::int64_t>{3, 6, 9, 12}));
  EXPECT_EQ(array_values<double>(xml, "type=\"Float64\""), std::vector<double>(m.vertices.data(), m.vertices.data() + 12));
}

TEST(Vtk, PointDataOfWrongLengthIsAnErrorAndWritesNothing) {
  TempDir dir;
  PointData data;
  data.scalars.emplace_back("pressure", Eigen::VectorXf::Zero(3));
  expect_error([&] { write_vtp_points(dir / "x.vtp", RowMatrixX3f::Zero(5, 3), data); },
               {"x.vtp", "'pressure'", "3 values", "expected 5"});
  EXPECT_TRUE(fs::is_empty(dir.path()));
}

TEST(Vtk, PvdCollection) {
  TempDir dir;
  write_pvd(dir / "fluid.pvd", {{0.0, "fluid/frame_0.vtp"}, {0.005, "fluid/frame_1.vtp"}, {0.01, "a&b.vtp"}});
  const std::string xml = read_file(dir / "fluid.pvd");
  EXPECT_EQ(xml.rfind("<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\"", 0), 0u);
  EXPECT_EQ(count(xml, "<DataSet "), 3u);
  EXPECT_NE(xml.find("timestep=\"0.005\" group=\"\" part=\"0\" file=\"fluid/frame_1.vtp\"/>"), std::string::npos);
  EXPECT_NE(xml.find("file=\"a&amp;b.vtp\""), std::string::npos);
  EXPECT_EQ(count(xml, "<Collection>"), count(xml, "</Collection>"));
}

}  // namespace
}  // namespace surfsup::io
