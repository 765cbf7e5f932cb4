#include "sdf/surface_toml.h"

#include <functional>
#include <map>
#include <sstream>

#include <fmt/format.h>

#include "core/error.h"
#include "io/mesh_io.h"
#include "sdf/csg.h"
#include "sdf/deep_sdf_shape.h"
#include "sdf/grid_sdf.h"
#include "sdf/neural_sdf.h"
#include "sdf/primitives.h"
#include "sdf/transform.h"

namespace surfsup::sdf {
namespace {

struct PrimitiveEntry {
  const ShapeSpec& (*spec)();
  std::function<SdfPtr(const std::vector<double>&)> make;
};

template <class S>
PrimitiveEntry entry() {
  return {&S::spec, [](const std::vector<double>& v) -> SdfPtr { return std::make_shared<S>(v); }};
}

const std::vector<PrimitiveEntry>& primitives() {
  static const std::vector<PrimitiveEntry> list = {
      entry<Sphere>(), entry<Box>(),    entry<Cylinder>(), entry<Cone>(),      entry<CappedCone>(),
      entry<Torus>(),  entry<Plane>(),  entry<Funnel>(),   entry<Bowl>(),      entry<Container>(),
  };
  return list;
}

const std::map<std::string, std::pair<CsgOp, bool>>& csg_types() {
  static const std::map<std::string, std::pair<CsgOp, bool>> m = {
      {"union", {CsgOp::kUnion, false}},
      {"intersection", {CsgOp::kIntersection, false}},
      {"difference", {CsgOp::kDifference, false}},
      {"smooth_union", {CsgOp::kUnion, true}},
      {"smooth_intersection", {CsgOp::kIntersection, true}},
      {"smooth_difference", {CsgOp::kDifference, true}},
  };
  return m;
}

std::vector<double> read_values(const TomlReader& r, const ShapeSpec& spec) {
  std::vector<double> values;
  for (const KeySpec& k : spec.keys) {
    std::vector<double> v = k.param_names.size() == 1 ? std::vector<double>{r.number(k.key)}
                                                      : r.numbers(k.key, k.param_names.size());
    for (double x : v) r.check_range(k.key, x, k.lower, k.upper);
    values.insert(values.end(), v.begin(), v.end());
  }
  return values;
}

SdfPtr apply_transform(SdfPtr node, const TomlReader& r) {
  TomlReader t = r.sub("transform");
  t.allow_only({"translate", "rotate_axis_angle", "scale"});
  Eigen::Vector3d translate = Eigen::Vector3d::Zero(), axis(0, 0, 1);
  double angle = 0.0, scale = 1.0;
  if (t.has("translate")) {
    auto v = t.numbers("translate", 3);
    for (double x : v) t.check_range("translate", x, -kMaxLength, kMaxLength);
    translate = {v[0], v[1], v[2]};
  }
  if (t.has("rotate_axis_angle")) {
    auto v = t.numbers("rotate_axis_angle", 4);
    axis = {v[0], v[1], v[2]};
    if (!(axis.norm() > 1e-12)) t.fail_at("rotate_axis_angle", "the rotation axis [x, y, z] must not be zero");
    angle = v[3];
  }
  if (t.has("scale")) {
    scale = t.number("scale");
    t.check_range("scale", scale, 1e-6, 1e6);
  }
  return std::make_shared<Transform>(std::move(node), translate, axis, angle, scale);
}

// A file named in a surface node: relative paths are relative to the folder of the TOML file.
std::filesystem::path resolve(const TomlReader& r, const std::string& file, std::string_view key = "file") {
  std::filesystem::path p(file);
  if (p.is_relative()) p = std::filesystem::path(r.file()).parent_path() / p;
  p = p.lexically_normal();
  if (!std::filesystem::exists(p)) r.fail_at(key, fmt::format("no such file: {}", p.string()));
  return p;
}

// { type = "mesh", file = "bunny.obj", resolution = 96, padding = 0.05 }: a grid SDF of a closed
// triangle mesh. { type = "grid", file = "x.h5" }: a grid SDF saved by GridSdf::save.
SdfPtr parse_grid_node(const TomlReader& r, const std::string& type) {
  const std::filesystem::path file = resolve(r, r.string("file"));
  if (type == "grid") return GridSdf::load(file);
  const std::int64_t resolution = r.integer_or("resolution", 96);
  r.check_range("resolution", static_cast<double>(resolution), 8, 1024);
  const double padding = r.number_or("padding", 0.05);
  r.check_range("padding", padding, 0.0, kMaxLength);
  auto g = GridSdf::from_mesh_resolution(io::read_mesh(file), static_cast<int>(resolution), padding);
  toml::table src;
  src.insert("type", "mesh");
  src.insert("file", file.string());
  src.insert("resolution", resolution);
  src.insert("padding", padding);
  g->set_source(std::move(src));
  return g;
}

std::string allowed_types() {
  std::string s;
  for (const auto& t : surface_types()) s += (s.empty() ? "" : ", ") + t;
  return s;
}

}  // namespace

std::vector<std::string> surface_types() {
  std::vector<std::string> out;
  for (const auto& e : primitives()) out.push_back(e.spec().type);
  for (const char* t : {"union", "intersection", "difference", "smooth_union", "smooth_intersection",
                        "smooth_difference", "mesh", "grid", "neural", "deepsdf"})
    out.emplace_back(t);
  return out;
}

SdfPtr parse_surface(const TomlReader& r) {
  const std::string type = r.string("type");
  std::vector<std::string> allowed = {"type", "name", "transform"};
  SdfPtr node;
  try {
    if (auto it = csg_types().find(type); it != csg_types().end()) {
      allowed.push_back("children");
      if (it->second.second) allowed.push_back("k");
      r.allow_only(allowed);
      std::vector<SdfPtr> kids;
      for (const auto& c : r.subs("children")) kids.push_back(parse_surface(c));
      if (kids.size() < 2) r.fail_at("children", fmt::format("'{}' needs at least 2 children, got {}", type, kids.size()));
      if (it->second.second) {
        double k = r.number("k");
        r.check_range("k", k, kMinLength, kMaxLength);
        node = std::make_shared<Csg>(it->second.first, std::move(kids), k);
      } else {
        node = std::make_shared<Csg>(it->second.first, std::move(kids));
      }
    } else if (type == "neural") {
      // { type = "neural", file = "x.h5" }: a network written by NeuralSdf::save (surfsup fit-sdf).
      allowed.emplace_back("file");
      r.allow_only(allowed);
      const std::filesystem::path file = resolve(r, r.string("file"));
      try {
        node = NeuralSdf::load(file);
      } catch (const Error& e) {
        r.fail_at("file", e.what());
      }
    } else if (type == "deepsdf") {
      // { type = "deepsdf", family = "x.h5", start = "<training shape>" | code = [...], bound = B }:
      // a member of a DeepSDF family (surfsup train-sdf), its code the design parameters.
      for (const char* k : {"family", "start", "code", "bound"}) allowed.emplace_back(k);
      r.allow_only(allowed);
      const std::filesystem::path file = resolve(r, r.string("family"), "family");
      std::shared_ptr<DeepSdfFamily> family;
      try {
        family = std::make_shared<DeepSdfFamily>(DeepSdfFamily::load(file));
      } catch (const Error& e) {
        r.fail_at("family", e.what());
      }
      if (r.has("start") == r.has("code")) r.fail_at("start", "give exactly one of start (a training shape's name) and code");
      Eigen::VectorXd z;
      if (r.has("start")) {
        try {
          z = family->code_of(r.string("start"));
        } catch (const Error& e) {
          r.fail_at("start", e.what());
        }
      } else {
        const std::vector<double> c = r.numbers("code");
        if (static_cast<int>(c.size()) != family->code_dim())
          r.fail_at("code", fmt::format("{} entries, the family's codes have {}", c.size(), family->code_dim()));
        z = Eigen::Map<const Eigen::VectorXd>(c.data(), static_cast<Eigen::Index>(c.size()));
      }
      const double bound = r.number_or("bound", std::max(1e-3, 5 * family->code_sigma));
      r.check_range("bound", bound, 1e-9, 1e6);
      try {
        node = std::make_shared<DeepSdfShape>(family, file.string(), z, bound);
      } catch (const Error& e) {
        r.fail_at(r.has("code") ? "code" : "start", e.what());
      }
    } else if (type == "mesh" || type == "grid") {
      for (const char* k : {"file", "resolution", "padding"})
        if (type == "mesh" || std::string(k) == "file") allowed.emplace_back(k);
      r.allow_only(allowed);
      node = parse_grid_node(r, type);
    } else {
      const PrimitiveEntry* e = nullptr;
      for (const auto& p : primitives())
        if (p.spec().type == type) e = &p;
      if (!e) r.fail_at("type", fmt::format("unknown surface type '{}' (known: {})", type, allowed_types()));
      for (const auto& k : e->spec().keys) allowed.push_back(k.key);
      r.allow_only(allowed);
      node = e->make(read_values(r, e->spec()));
    }
  } catch (const Error& err) {
    // Constraint errors from constructors carry no location yet: add the node's.
    std::string what = err.what();
    if (what.rfind(r.file(), 0) == 0) throw;
    r.fail_at("", what);
  }
  if (r.has("transform")) node = apply_transform(std::move(node), r);
  if (r.has("name")) node->set_name(r.string("name"));
  return node;
}

SdfPtr load_surface_file(const std::filesystem::path& path) {
  toml::table doc = read_toml_file(path);
  TomlReader root(doc, path.string(), "");
  root.allow_only({"surface"});
  return parse_surface(root.sub("surface"));
}

std::string surface_to_toml(const Sdf& sdf) {
  toml::table doc;
  doc.insert("surface", sdf.to_toml());
  std::ostringstream ss;
  ss << doc << "\n";
  return ss.str();
}

}  // namespace surfsup::sdf
