#include "io/furniture_catalog.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <set>
#include <sstream>

#include <Eigen/LU>

#include "core/error.h"
#include "io/mesh_io.h"
#include "io/properties.h"
#include "io/zip_archive.h"

namespace surfsup::io {
namespace {

constexpr const char* kCatalogue = "PluginFurnitureCatalog.properties";

std::vector<double> numbers(const std::string& text) {
  std::vector<double> out;
  std::istringstream in(text);
  in.imbue(std::locale::classic());
  std::string token;
  while (in >> token) {
    double v = 0;
    const auto [end, ec] = std::from_chars(token.data(), token.data() + token.size(), v);
    if (ec != std::errc() || end != token.data() + token.size() || !std::isfinite(v)) return {};
    out.push_back(v);
  }
  return out;
}

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

}  // namespace

std::vector<FurniturePiece> read_furniture_catalog(const ZipArchive& archive) {
  const std::string where = archive.path().string() + ":" + kCatalogue;
  if (!archive.contains(kCatalogue)) fail("{}: not a Sweet Home 3D furniture library (no {})", archive.path().string(), kCatalogue);
  const auto props = parse_properties(archive.read(kCatalogue), where);
  // Group the indexed keys by piece: "name#3" -> piece 3, key "name".
  std::map<int, std::map<std::string, std::string>> by_index;
  for (const auto& [key, value] : props) {
    const auto hash = key.rfind('#');
    if (hash == std::string::npos) continue;
    int index = 0;
    const char* first = key.data() + hash + 1;
    const char* last = key.data() + key.size();
    const auto [end, ec] = std::from_chars(first, last, index);
    if (ec != std::errc() || end != last) continue;  // e.g. "id=...#armchair" values, not indexed keys
    by_index[index][key.substr(0, hash)] = value;
  }
  const std::string library = archive.path().stem().string();
  std::vector<FurniturePiece> out;
  for (auto& entry : by_index) {
    // Not a structured binding: lambdas capture those only from clang 16 on.
    const int index = entry.first;
    std::map<std::string, std::string>& keys = entry.second;
    const auto get = [&](const char* k) -> std::string {
      const auto it = keys.find(k);
      return it == keys.end() ? std::string() : it->second;
    };
    std::string model = get("model");
    if (model.empty() || lower(model).size() < 4 || lower(model).substr(model.size() - 4) != ".obj") continue;
    if (model.front() == '/') model.erase(0, 1);
    const auto key_error = [&](const char* k, const char* what) {
      fail("{}: {}#{} = '{}': {}", where, k, index, get(k), what);
    };
    if (!archive.contains(model)) key_error("model", "no such entry in the archive");
    FurniturePiece p;
    p.index = index;
    p.library = library;
    p.id = get("id");
    p.name = get("name");
    p.category = get("category");
    p.creator = get("creator");
    p.tags = get("tags");
    p.model = model;
    // Sweet Home 3D: width along x, depth along the plan's y, height up.
    const char* axes[3] = {"width", "depth", "height"};
    for (int a = 0; a < 3; ++a) {
      const std::vector<double> v = numbers(get(axes[a]));
      if (v.size() != 1 || !(v[0] > 0)) key_error(axes[a], "expected one positive number (centimetres)");
      p.size_cm[a] = v[0];
    }
    if (keys.count("modelRotation")) {
      const std::vector<double> v = numbers(get("modelRotation"));
      if (v.size() != 9) key_error("modelRotation", "expected 9 numbers (a 3 x 3 matrix, row by row)");
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) p.model_rotation(r, c) = v[static_cast<std::size_t>(3 * r + c)];
      const double det = p.model_rotation.determinant();
      if (!(std::abs(std::abs(det) - 1.0) < 1e-3)) key_error("modelRotation", "not a rotation (|det| != 1)");
    }
    p.keys = std::move(keys);
    out.push_back(std::move(p));
  }
  return out;
}

TriangleMesh furniture_mesh(const ZipArchive& archive, const FurniturePiece& piece) {
  const std::string where = archive.path().string() + ":" + piece.model;
  TriangleMesh mesh = parse_obj(archive.read(piece.model), where);
  if (mesh.faces.rows() == 0) fail("{}: the model has no faces", where);
  // Rotate (Sweet Home 3D's frame), then scale the bounding box to width x height x depth.
  RowMatrixX3d v = mesh.vertices * piece.model_rotation.transpose();
  const Eigen::RowVector3d lo = v.colwise().minCoeff(), hi = v.colwise().maxCoeff();
  const Eigen::RowVector3d extent = hi - lo;
  // Sweet Home 3D's axes: x = width, y = height, z = depth.
  const Eigen::Vector3d target_m(piece.size_cm[0] / 100, piece.size_cm[2] / 100, piece.size_cm[1] / 100);
  Eigen::RowVector3d scale;
  for (int a = 0; a < 3; ++a) {
    // A flat model (zero extent along an axis) keeps that axis unscaled.
    scale[a] = extent[a] > 0 ? target_m[a] / extent[a] : 1.0;
  }
  const Eigen::RowVector3d centre = 0.5 * (lo + hi);
  for (Eigen::Index i = 0; i < v.rows(); ++i) {
    const Eigen::RowVector3d s = (v.row(i) - centre).cwiseProduct(scale);
    v.row(i) = Eigen::RowVector3d(s[0], -s[2], s[1]);  // (x, y, z) -> (x, -z, y): z up, proper
  }
  v.col(2).array() -= v.col(2).minCoeff();
  mesh.vertices = v;
  return mesh;
}

std::string furniture_library_licence(const ZipArchive& archive) {
  if (!archive.contains("LICENSE.TXT")) return {};
  const std::string text = archive.read("LICENSE.TXT", 1 << 20);
  std::vector<std::string> lines;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) {
    const auto b = line.find_first_not_of(" \t\r");
    const auto e = line.find_last_not_of(" \t\r");
    lines.push_back(b == std::string::npos ? std::string() : line.substr(b, e - b + 1));
  }
  for (std::size_t i = 0; i < lines.size(); ++i) {
    const auto at = lines[i].find("Creative Commons");
    if (at == std::string::npos) continue;
    std::string out = lines[i].substr(at);
    // The licence's name may run on to the next line ("... Zero (Public Domain)\nlicense:").
    if (i + 1 < lines.size() && !lines[i + 1].empty() && lines[i + 1].find("http") == std::string::npos &&
        out.find("license") == std::string::npos)
      out += " " + lines[++i];
    for (std::size_t j = i + 1; j < lines.size() && j <= i + 3; ++j)
      if (lines[j].rfind("http", 0) == 0) {
        out += " " + lines[j];
        break;
      }
    return out;
  }
  for (const std::string& l : lines)
    if (!l.empty() && l != "LICENSE") return l;
  return {};
}

}  // namespace surfsup::io
