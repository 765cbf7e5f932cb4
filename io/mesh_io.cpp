#include "io/mesh_io.h"

#include <algorithm>
#include <array>
#include <bit>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <iterator>
#include <limits>
#include <map>
#include <optional>
#include <string_view>
#include <vector>

#include <Eigen/Geometry>

#include "core/atomic_path.h"
#include "core/error.h"
#include "io/vtk.h"

namespace surfsup::io {
namespace fs = std::filesystem;

static_assert(std::endian::native == std::endian::little, "binary STL/PLY I/O assumes a little-endian host");

namespace {

using Vec3 = std::array<double, 3>;
using Tri = std::array<int, 3>;

TriangleMesh make_mesh(const std::vector<Vec3>& vertices, const std::vector<Tri>& faces) {
  TriangleMesh mesh;
  mesh.vertices.resize(static_cast<Eigen::Index>(vertices.size()), 3);
  for (std::size_t i = 0; i < vertices.size(); ++i)
    for (int k = 0; k < 3; ++k) mesh.vertices(static_cast<Eigen::Index>(i), k) = vertices[i][k];
  mesh.faces.resize(static_cast<Eigen::Index>(faces.size()), 3);
  for (std::size_t i = 0; i < faces.size(); ++i)
    for (int k = 0; k < 3; ++k) mesh.faces(static_cast<Eigen::Index>(i), k) = faces[i][k];
  return mesh;
}

// Gives vertices with identical coordinates one index (STL stores each triangle's corners).
class VertexWelder {
 public:
  int add(const Vec3& p) {
    const auto [it, inserted] = index_.try_emplace(p, static_cast<int>(vertices_.size()));
    if (inserted) vertices_.push_back(p);
    return it->second;
  }
  const std::vector<Vec3>& vertices() const { return vertices_; }

 private:
  std::map<Vec3, int> index_;  // coordinates are finite, so < is a strict weak order
  std::vector<Vec3> vertices_;
};

std::optional<double> parse_double(std::string_view s) {
  if (s.starts_with('+')) s.remove_prefix(1);
  double v = 0;
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec != std::errc() || end != s.data() + s.size()) return std::nullopt;
  return v;
}

std::optional<long long> parse_integer(std::string_view s) {
  if (s.starts_with('+')) s.remove_prefix(1);
  long long v = 0;
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec != std::errc() || end != s.data() + s.size()) return std::nullopt;
  return v;
}

bool is_space(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\f' || c == '\v'; }

std::vector<std::string_view> split(std::string_view line) {
  std::vector<std::string_view> tokens;
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && is_space(line[i])) ++i;
    const std::size_t start = i;
    while (i < line.size() && !is_space(line[i])) ++i;
    if (i > start) tokens.push_back(line.substr(start, i - start));
  }
  return tokens;
}

// Calls fn(line number, line without its # comment) for each line of a text file.
template <class Fn>
void for_each_line(std::string_view text, Fn&& fn) {
  std::size_t pos = 0;
  for (int line_number = 1; pos < text.size(); ++line_number) {
    std::size_t end = text.find('\n', pos);
    if (end == std::string_view::npos) end = text.size();
    const std::string_view line = text.substr(pos, end - pos);
    pos = end + 1;
    fn(line_number, line.substr(0, line.find('#')));
  }
}

// Whitespace-separated tokens of a text, with their line numbers (1-based).
class Tokenizer {
 public:
  Tokenizer(std::string_view text, std::string where, int first_line = 1)
      : text_(text), where_(std::move(where)), line_(first_line) {}

  // The next token, or nullopt at the end (line() then stays at the last token's line).
  std::optional<std::string_view> next() {
    const int line = line_;
    while (pos_ < text_.size() && is_space(text_[pos_])) {
      if (text_[pos_] == '\n') ++line_;
      ++pos_;
    }
    if (pos_ == text_.size()) {
      line_ = line;
      return std::nullopt;
    }
    const std::size_t start = pos_;
    while (pos_ < text_.size() && !is_space(text_[pos_])) ++pos_;
    return text_.substr(start, pos_ - start);
  }
  std::string_view expect_token(std::string_view what) {
    const auto t = next();
    if (!t) fail("{}:{}: expected {}, found end of file", where_, line_, what);
    return *t;
  }
  void expect(std::string_view keyword) {
    const std::string_view t = expect_token(fmt::format("'{}'", keyword));
    if (t != keyword) fail("{}:{}: expected '{}', found '{}'", where_, line_, keyword, t);
  }
  double expect_number() {
    const std::string_view t = expect_token("a number");
    const auto v = parse_double(t);
    if (!v || !std::isfinite(*v)) fail("{}:{}: expected a finite number, found '{}'", where_, line_, t);
    return *v;
  }
  void skip_line() {
    while (pos_ < text_.size() && text_[pos_] != '\n') ++pos_;
  }
  int line() const { return line_; }
  const std::string& where() const { return where_; }

 private:
  std::string_view text_;
  std::string where_;
  std::size_t pos_ = 0;
  int line_;
};

template <class T>
void put(std::string& out, T value) {
  char bytes[sizeof(T)];
  std::memcpy(bytes, &value, sizeof(T));
  out.append(bytes, sizeof(T));
}

template <class T>
T get(const std::string& bytes, std::size_t offset) {
  T value;
  std::memcpy(&value, bytes.data() + offset, sizeof(T));
  return value;
}

std::string lower_extension(const fs::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext;
}

// ---- STL --------------------------------------------------------------------------------

TriangleMesh read_stl_binary(const std::string& bytes, const std::string& where) {
  const auto count = get<std::uint32_t>(bytes, 80);
  VertexWelder welder;
  std::vector<Tri> faces;
  faces.reserve(count);
  for (std::uint32_t f = 0; f < count; ++f) {
    const std::size_t offset = 84 + 50 * std::size_t{f};
    Tri tri;
    for (int c = 0; c < 3; ++c) {
      Vec3 p;
      for (int k = 0; k < 3; ++k) p[k] = get<float>(bytes, offset + 12 + 12 * c + 4 * k);
      if (!std::isfinite(p[0]) || !std::isfinite(p[1]) || !std::isfinite(p[2]))
        fail("{}: byte offset {}: triangle {} has a non-finite vertex", where, offset + 12 + 12 * c, f);
      tri[c] = welder.add(p);
    }
    faces.push_back(tri);
  }
  return make_mesh(welder.vertices(), faces);
}

TriangleMesh read_stl_ascii(const std::string& text, const std::string& where) {
  Tokenizer in(text, where);
  VertexWelder welder;
  std::vector<Tri> faces;
  in.expect("solid");
  in.skip_line();  // the solid's name
  while (true) {
    const std::string_view t = in.expect_token("'facet' or 'endsolid'");
    if (t == "endsolid") {
      in.skip_line();
      const auto more = in.next();
      if (!more) break;
      if (*more != "solid") fail("{}:{}: expected 'solid' or end of file, found '{}'", where, in.line(), *more);
      in.skip_line();
      continue;
    }
    if (t != "facet") fail("{}:{}: expected 'facet' or 'endsolid', found '{}'", where, in.line(), t);
    in.expect("normal");
    for (int k = 0; k < 3; ++k) in.expect_number();
    in.expect("outer");
    in.expect("loop");
    Tri tri;
    for (int c = 0; c < 3; ++c) {
      in.expect("vertex");
      Vec3 p;
      for (int k = 0; k < 3; ++k) p[k] = in.expect_number();
      tri[c] = welder.add(p);
    }
    in.expect("endloop");
    in.expect("endfacet");
    faces.push_back(tri);
  }
  return make_mesh(welder.vertices(), faces);
}

// ---- PLY --------------------------------------------------------------------------------

enum class PlyType { kInt8, kUInt8, kInt16, kUInt16, kInt32, kUInt32, kFloat32, kFloat64 };

std::optional<PlyType> parse_ply_type(std::string_view s) {
  static const std::map<std::string_view, PlyType> kTypes = {
      {"char", PlyType::kInt8},     {"int8", PlyType::kInt8},       {"uchar", PlyType::kUInt8},
      {"uint8", PlyType::kUInt8},   {"short", PlyType::kInt16},     {"int16", PlyType::kInt16},
      {"ushort", PlyType::kUInt16}, {"uint16", PlyType::kUInt16},   {"int", PlyType::kInt32},
      {"int32", PlyType::kInt32},   {"uint", PlyType::kUInt32},     {"uint32", PlyType::kUInt32},
      {"float", PlyType::kFloat32}, {"float32", PlyType::kFloat32}, {"double", PlyType::kFloat64},
      {"float64", PlyType::kFloat64}};
  const auto it = kTypes.find(s);
  if (it == kTypes.end()) return std::nullopt;
  return it->second;
}

bool is_integer_type(PlyType t) { return t != PlyType::kFloat32 && t != PlyType::kFloat64; }

struct PlyProperty {
  std::string name;
  PlyType type = PlyType::kFloat32;  // of the items, for a list
  std::optional<PlyType> count_type;  // set for a list
};

struct PlyElement {
  std::string name;
  std::size_t count = 0;
  std::vector<PlyProperty> properties;
};

// The values of a PLY body, in order, from ASCII tokens or little-endian binary.
class PlyBody {
 public:
  PlyBody(const std::string& bytes, std::size_t start, int first_line, bool binary, const std::string& where)
      : bytes_(bytes), pos_(start), binary_(binary), tokens_(std::string_view(bytes).substr(start), where, first_line),
        where_(where) {}

  double next(PlyType type) {
    if (!binary_) {
      const std::string_view t = tokens_.expect_token("a number");
      const auto v = parse_double(t);
      if (!v || !std::isfinite(*v) || (is_integer_type(type) && *v != std::floor(*v)))
        fail("{}:{}: expected {}, found '{}'", where_, tokens_.line(),
             is_integer_type(type) ? "an integer" : "a finite number", t);
      return *v;
    }
    const std::size_t size = type_size(type);
    if (pos_ + size > bytes_.size()) fail("{}: byte offset {}: unexpected end of file", where_, pos_);
    const std::size_t at = std::exchange(pos_, pos_ + size);
    switch (type) {
      case PlyType::kInt8: return get<std::int8_t>(bytes_, at);
      case PlyType::kUInt8: return get<std::uint8_t>(bytes_, at);
      case PlyType::kInt16: return get<std::int16_t>(bytes_, at);
      case PlyType::kUInt16: return get<std::uint16_t>(bytes_, at);
      case PlyType::kInt32: return get<std::int32_t>(bytes_, at);
      case PlyType::kUInt32: return get<std::uint32_t>(bytes_, at);
      case PlyType::kFloat32: return get<float>(bytes_, at);
      case PlyType::kFloat64: return get<double>(bytes_, at);
    }
    return 0;
  }
  // Error unless every value has been read.
  void expect_end() {
    if (binary_ ? pos_ != bytes_.size() : tokens_.next().has_value())
      fail("{}{}: data continues after the last element", where_, location());
  }
  // ":<line>" (ASCII) or ": byte offset <n>" (binary), to follow the file name in messages.
  std::string location() const {
    return binary_ ? fmt::format(": byte offset {}", pos_) : fmt::format(":{}", tokens_.line());
  }

 private:
  static std::size_t type_size(PlyType t) {
    switch (t) {
      case PlyType::kInt8: case PlyType::kUInt8: return 1;
      case PlyType::kInt16: case PlyType::kUInt16: return 2;
      case PlyType::kInt32: case PlyType::kUInt32: case PlyType::kFloat32: return 4;
      case PlyType::kFloat64: return 8;
    }
    return 0;
  }

  const std::string& bytes_;
  std::size_t pos_;
  bool binary_;
  Tokenizer tokens_;
  const std::string& where_;
};

struct PlyHeader {
  bool binary = false;
  std::vector<PlyElement> elements;
  std::size_t body_start = 0;
  int body_line = 0;  // line number where the body starts (ASCII)
};

PlyHeader read_ply_header(const std::string& bytes, const std::string& where) {
  PlyHeader header;
  std::size_t pos = 0;
  int line_number = 0;
  bool has_format = false;
  while (true) {
    const std::size_t end = bytes.find('\n', pos);
    if (end == std::string::npos) fail("{}: no 'end_header' line", where);
    const std::string_view line = std::string_view(bytes).substr(pos, end - pos);
    pos = end + 1;
    ++line_number;
    const std::vector<std::string_view> t = split(line);
    if (line_number == 1) {
      if (t.size() != 1 || t[0] != "ply") fail("{}:1: expected 'ply', found '{}'", where, line);
      continue;
    }
    if (t.empty() || t[0] == "comment" || t[0] == "obj_info") continue;
    if (t[0] == "end_header") break;
    if (t[0] == "format") {
      if (t.size() != 3 || t[2] != "1.0") fail("{}:{}: expected 'format <ascii|binary_little_endian> 1.0', found '{}'", where, line_number, line);
      if (t[1] == "binary_little_endian") header.binary = true;
      else if (t[1] != "ascii") fail("{}:{}: format '{}' is not supported (ascii or binary_little_endian)", where, line_number, t[1]);
      has_format = true;
    } else if (t[0] == "element") {
      const auto count = t.size() == 3 ? parse_integer(t[2]) : std::nullopt;
      if (!count || *count < 0) fail("{}:{}: expected 'element <name> <count>', found '{}'", where, line_number, line);
      header.elements.push_back({std::string(t[1]), static_cast<std::size_t>(*count), {}});
    } else if (t[0] == "property") {
      if (header.elements.empty()) fail("{}:{}: property before any element", where, line_number);
      PlyProperty p;
      if (t.size() == 5 && t[1] == "list") {
        p.count_type = parse_ply_type(t[2]);
        const auto item = parse_ply_type(t[3]);
        if (!p.count_type || !is_integer_type(*p.count_type) || !item)
          fail("{}:{}: bad list property '{}' (expected 'property list <integer type> <type> <name>')", where, line_number, line);
        p.type = *item;
        p.name = t[4];
      } else {
        const auto type = t.size() == 3 ? parse_ply_type(t[1]) : std::nullopt;
        if (!type) fail("{}:{}: bad property '{}' (expected 'property <type> <name>')", where, line_number, line);
        p.type = *type;
        p.name = t[2];
      }
      header.elements.back().properties.push_back(p);
    } else {
      fail("{}:{}: unknown header line '{}'", where, line_number, line);
    }
  }
  if (!has_format) fail("{}: the header has no 'format' line", where);
  header.body_start = pos;
  header.body_line = line_number + 1;
  return header;
}

std::optional<std::size_t> find_property(const PlyElement& e, std::initializer_list<std::string_view> names) {
  for (std::size_t i = 0; i < e.properties.size(); ++i)
    if (std::find(names.begin(), names.end(), e.properties[i].name) != names.end()) return i;
  return std::nullopt;
}

}  // namespace

// ---- public -----------------------------------------------------------------------------

void check_mesh(const TriangleMesh& mesh, const std::string& where) {
  const auto n = static_cast<int>(mesh.vertices.rows());
  for (Eigen::Index f = 0; f < mesh.faces.rows(); ++f)
    for (int k = 0; k < 3; ++k)
      if (mesh.faces(f, k) < 0 || mesh.faces(f, k) >= n)
        fail("{}: face {} has vertex index {}, expected 0 <= index < {} (the vertex count)", where, f,
             mesh.faces(f, k), n);
}

void write_stl(const fs::path& path, const TriangleMesh& mesh) {
  check_mesh(mesh, path.string());
  if (mesh.faces.rows() > std::numeric_limits<std::uint32_t>::max())
    fail("{}: {} faces do not fit a binary STL", path.string(), mesh.faces.rows());
  std::string out(80, '\0');
  out.replace(0, 18, "surfsup binary STL");
  put(out, static_cast<std::uint32_t>(mesh.faces.rows()));
  for (Eigen::Index f = 0; f < mesh.faces.rows(); ++f) {
    const Eigen::Vector3d a = mesh.vertices.row(mesh.faces(f, 0));
    const Eigen::Vector3d b = mesh.vertices.row(mesh.faces(f, 1));
    const Eigen::Vector3d c = mesh.vertices.row(mesh.faces(f, 2));
    Eigen::Vector3d n = (b - a).cross(c - a);
    n = n.norm() > 0 ? Eigen::Vector3d(n.normalized()) : Eigen::Vector3d::Zero();
    for (const Eigen::Vector3d& v : {n, a, b, c})
      for (int k = 0; k < 3; ++k) put(out, static_cast<float>(v[k]));
    put(out, std::uint16_t{0});
  }
  write_file_atomic(path, out);
}

TriangleMesh read_stl(const fs::path& path) {
  const std::string where = path.string();
  const std::string bytes = read_file(path);
  if (bytes.size() >= 84) {
    const std::size_t expected = 84 + 50 * std::size_t{get<std::uint32_t>(bytes, 80)};
    if (bytes.size() == expected) return read_stl_binary(bytes, where);
  }
  const std::vector<std::string_view> first = split(std::string_view(bytes).substr(0, 80));
  if (!first.empty() && first[0] == "solid") return read_stl_ascii(bytes, where);
  if (bytes.size() < 84) fail("{}: not an STL file: {} bytes, too short for binary STL and not ASCII ('solid ...')", where, bytes.size());
  fail("{}: not an STL file: {} bytes, but the binary header announces {} triangles ({} bytes), and it does not "
       "start with 'solid'",
       where, bytes.size(), get<std::uint32_t>(bytes, 80), 84 + 50 * std::size_t{get<std::uint32_t>(bytes, 80)});
}

void write_obj(const fs::path& path, const TriangleMesh& mesh) {
  check_mesh(mesh, path.string());
  std::string out = "# surfsup\n";
  auto it = std::back_inserter(out);
  for (Eigen::Index v = 0; v < mesh.vertices.rows(); ++v)
    fmt::format_to(it, "v {} {} {}\n", mesh.vertices(v, 0), mesh.vertices(v, 1), mesh.vertices(v, 2));
  for (Eigen::Index f = 0; f < mesh.faces.rows(); ++f)
    fmt::format_to(it, "f {} {} {}\n", mesh.faces(f, 0) + 1, mesh.faces(f, 1) + 1, mesh.faces(f, 2) + 1);
  write_file_atomic(path, out);
}

TriangleMesh read_obj(const fs::path& path) { return parse_obj(read_file(path), path.string()); }

TriangleMesh parse_obj(std::string_view text, const std::string& where) {
  std::vector<Vec3> vertices;
  std::vector<Tri> faces;
  for_each_line(text, [&](int line_number, std::string_view line) {
    const std::vector<std::string_view> t = split(line);
    if (t.empty()) return;
    if (t[0] == "v") {
      // x y z, optionally w or r g b: only x y z are used.
      if (t.size() < 4 || t.size() > 8) fail("{}:{}: expected 'v x y z', found '{}'", where, line_number, line);
      Vec3 p;
      for (int k = 0; k < 3; ++k) {
        const auto v = parse_double(t[1 + k]);
        if (!v || !std::isfinite(*v)) fail("{}:{}: expected a finite number, found '{}'", where, line_number, t[1 + k]);
        p[k] = *v;
      }
      vertices.push_back(p);
    } else if (t[0] == "f") {
      // A face of one or two vertices (a point or line some exporters write as 'f', e.g. the
      // sweethome3d-furniture cafe chair) has no area: its indices are checked, no triangle made.
      if (t.size() < 2) fail("{}:{}: a face needs vertices, found '{}'", where, line_number, line);
      std::vector<int> polygon;
      for (std::size_t i = 1; i < t.size(); ++i) {
        const std::string_view corner = t[i].substr(0, t[i].find('/'));
        const auto index = parse_integer(corner);
        const auto n = static_cast<long long>(vertices.size());
        if (!index || *index == 0) fail("{}:{}: expected a vertex index (1-based, or negative), found '{}'", where, line_number, t[i]);
        const long long resolved = *index > 0 ? *index - 1 : n + *index;
        if (resolved < 0 || resolved >= n)
          fail("{}:{}: vertex index {} is out of range ({} vertices defined so far)", where, line_number, *index, n);
        polygon.push_back(static_cast<int>(resolved));
      }
      for (std::size_t i = 1; i + 1 < polygon.size(); ++i) faces.push_back({polygon[0], polygon[i], polygon[i + 1]});
    } else if (!(t[0] == "vt" || t[0] == "vn" || t[0] == "vp" || t[0] == "g" || t[0] == "o" || t[0] == "s" ||
                 t[0] == "l" || t[0] == "p" || t[0] == "usemtl" || t[0] == "mtllib")) {
      fail("{}:{}: unsupported OBJ statement '{}'", where, line_number, t[0]);
    }
  });
  return make_mesh(vertices, faces);
}

void write_ply(const fs::path& path, const TriangleMesh& mesh) {
  check_mesh(mesh, path.string());
  std::string out = fmt::format(
      "ply\nformat binary_little_endian 1.0\ncomment surfsup\nelement vertex {}\nproperty double x\n"
      "property double y\nproperty double z\nelement face {}\nproperty list uchar int vertex_indices\nend_header\n",
      mesh.vertices.rows(), mesh.faces.rows());
  for (Eigen::Index v = 0; v < mesh.vertices.rows(); ++v)
    for (int k = 0; k < 3; ++k) put(out, mesh.vertices(v, k));
  for (Eigen::Index f = 0; f < mesh.faces.rows(); ++f) {
    put(out, std::uint8_t{3});
    for (int k = 0; k < 3; ++k) put(out, static_cast<std::int32_t>(mesh.faces(f, k)));
  }
  write_file_atomic(path, out);
}

TriangleMesh read_ply(const fs::path& path) {
  const std::string where = path.string();
  const std::string bytes = read_file(path);
  const PlyHeader header = read_ply_header(bytes, where);
  PlyBody body(bytes, header.body_start, header.body_line, header.binary, where);
  std::vector<Vec3> vertices;
  std::vector<Tri> faces;
  bool has_vertex = false;
  for (const PlyElement& e : header.elements) {
    std::array<std::optional<std::size_t>, 3> xyz;
    std::optional<std::size_t> indices;
    if (e.name == "vertex") {
      has_vertex = true;
      xyz = {find_property(e, {"x"}), find_property(e, {"y"}), find_property(e, {"z"})};
      if (!xyz[0] || !xyz[1] || !xyz[2]) fail("{}: element 'vertex' lacks property x, y or z", where);
    } else if (e.name == "face") {
      indices = find_property(e, {"vertex_indices", "vertex_index"});
      if (!indices || !e.properties[*indices].count_type)
        fail("{}: element 'face' lacks the list property vertex_indices", where);
    }
    for (std::size_t i = 0; i < e.count; ++i) {
      Vec3 p{};
      for (std::size_t k = 0; k < e.properties.size(); ++k) {
        const PlyProperty& prop = e.properties[k];
        if (!prop.count_type) {
          const double v = body.next(prop.type);
          for (int c = 0; c < 3; ++c)
            if (xyz[c] == k) p[c] = v;
          continue;
        }
        const double n = body.next(*prop.count_type);
        if (n < 0) fail("{}{}: {} #{}: negative list length {}", where, body.location(), e.name, i, n);
        std::vector<int> polygon;
        for (double j = 0; j < n; ++j) {
          const double v = body.next(prop.type);
          if (v != std::floor(v) || v < 0 || v > std::numeric_limits<int>::max())
            fail("{}{}: {} #{}: expected a vertex index, found {}", where, body.location(), e.name, i, v);
          polygon.push_back(static_cast<int>(v));
        }
        if (indices != k) continue;
        if (polygon.size() < 3) fail("{}{}: face #{} has {} vertices, expected at least 3", where, body.location(), i, polygon.size());
        for (std::size_t j = 1; j + 1 < polygon.size(); ++j) faces.push_back({polygon[0], polygon[j], polygon[j + 1]});
      }
      if (xyz[0]) vertices.push_back(p);
    }
  }
  body.expect_end();
  if (!has_vertex) fail("{}: no 'vertex' element", where);
  TriangleMesh mesh = make_mesh(vertices, faces);
  check_mesh(mesh, where);
  return mesh;
}

TriangleMesh read_off(const fs::path& path) {
  const std::string where = path.string();
  const std::string text = read_file(path);
  // Tokens with their line numbers, comments (#) removed.
  std::vector<std::pair<std::string_view, int>> tokens;
  for_each_line(text, [&](int line_number, std::string_view line) {
    for (const std::string_view t : split(line)) tokens.emplace_back(t, line_number);
  });
  std::size_t at = 0;
  const auto line_of = [&] { return at < tokens.size() ? tokens[at].second : (tokens.empty() ? 1 : tokens.back().second); };
  const auto next = [&](const char* what) -> std::string_view {
    if (at >= tokens.size()) fail("{}:{}: the file ends where {} was expected", where, line_of(), what);
    return tokens[at++].first;
  };
  const auto integer = [&](const char* what, long long lo, long long hi) {
    const int line = line_of();
    const std::string_view t = next(what);
    const auto v = parse_integer(t);
    if (!v || *v < lo || *v > hi) fail("{}:{}: expected {} (an integer in [{}, {}]), found '{}'", where, line, what, lo, hi, t);
    return *v;
  };
  const std::string_view magic = next("the OFF keyword");
  bool colours = false, normals = false;
  if (magic == "COFF") colours = true;
  else if (magic == "NOFF") normals = true;
  else if (magic == "CNOFF" || magic == "NCOFF") colours = normals = true;
  else if (magic != "OFF") fail("{}:1: not an OFF file (it starts with '{}', expected OFF, COFF, NOFF or CNOFF)", where, magic);
  const long long nv = integer("the vertex count", 0, 100000000), nf = integer("the face count", 0, 100000000);
  integer("the edge count", 0, 1LL << 40);
  // The counts are checked against what the file holds before anything is allocated (found by
  // tests/fuzz: a header claiming 33 million vertices asked for 800 MB): a vertex needs 3 values
  // (more with normals or colours), a face at least its vertex count.
  const long long per_vertex = 3 + (normals ? 3 : 0) + (colours ? 4 : 0);
  const long long left = static_cast<long long>(tokens.size() - at);
  if (nv * per_vertex + nf > left)
    fail("{}:{}: the header claims {} vertices and {} faces, which need at least {} values, but the file holds {}",
         where, tokens[at - 1].second, nv, nf, nv * per_vertex + nf, left);
  std::vector<Vec3> vertices(static_cast<std::size_t>(nv));
  for (auto& v : vertices) {
    for (int k = 0; k < 3; ++k) {
      const int line = line_of();
      const std::string_view t = next("a vertex coordinate");
      const auto x = parse_double(t);
      if (!x || !std::isfinite(*x)) fail("{}:{}: expected a finite vertex coordinate, found '{}'", where, line, t);
      v[static_cast<std::size_t>(k)] = *x;
    }
    for (int k = 0; k < (normals ? 3 : 0) + (colours ? 4 : 0); ++k) next("a vertex normal or colour");  // not used
  }
  std::vector<Tri> faces;
  for (long long f = 0; f < nf; ++f) {
    const int line = line_of();
    const long long n = integer("a face's vertex count", 3, 1000);
    std::vector<int> polygon;
    for (long long i = 0; i < n; ++i) polygon.push_back(static_cast<int>(integer("a vertex index", 0, nv - 1)));
    for (std::size_t i = 1; i + 1 < polygon.size(); ++i) faces.push_back({polygon[0], polygon[i], polygon[i + 1]});
    // An optional colour may follow on the face's line.
    while (at < tokens.size() && tokens[at].second == line) ++at;
  }
  if (at < tokens.size()) fail("{}:{}: unexpected '{}' after the {} faces", where, tokens[at].second, tokens[at].first, nf);
  return make_mesh(vertices, faces);
}

void write_mesh(const fs::path& path, const TriangleMesh& mesh) {
  const std::string ext = lower_extension(path);
  if (ext == ".stl") return write_stl(path, mesh);
  if (ext == ".obj") return write_obj(path, mesh);
  if (ext == ".ply") return write_ply(path, mesh);
  if (ext == ".vtp") return write_vtp_mesh(path, mesh);
  fail("{}: unknown mesh extension '{}' (expected .stl, .obj, .ply or .vtp)", path.string(), ext);
}

TriangleMesh read_mesh(const fs::path& path) {
  const std::string ext = lower_extension(path);
  if (ext == ".stl") return read_stl(path);
  if (ext == ".obj") return read_obj(path);
  if (ext == ".ply") return read_ply(path);
  if (ext == ".off") return read_off(path);
  fail("{}: cannot read meshes with extension '{}' (expected .stl, .obj, .ply or .off)", path.string(), ext);
}

}  // namespace surfsup::io
