#include "apps/sdf_family_recipe.h"

#include <algorithm>
#include <cctype>

#include "core/error.h"
#include "core/toml_reader.h"

namespace surfsup::apps {
namespace {

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

}  // namespace

SdfFamilyRecipe parse_sdf_family_recipe(const std::filesystem::path& path) {
  const toml::table t = read_toml_file(path);
  const TomlReader root(t, path.string(), "");
  root.allow_only({"family", "source", "placement", "samples"});
  SdfFamilyRecipe r;
  r.file = path;
  const TomlReader family = root.sub("family");
  family.allow_only({"name", "samples"});
  r.name = family.string("name");
  if (r.name.empty() || r.name.find_first_of("/\\") != std::string::npos)
    family.fail_at("name", "must be a non-empty name without slashes");
  r.samples = family.string("samples");
  if (r.samples.empty()) family.fail_at("samples", "must name a folder");

  const TomlReader source = root.sub("source");
  source.allow_only({"libraries", "include", "exclude"});
  for (const std::string& l : source.strings("libraries")) r.libraries.emplace_back(l);
  if (r.libraries.empty()) source.fail_at("libraries", "must list at least one .sh3f library");
  for (const std::string& s : source.strings("include")) r.include.push_back(lower(s));
  if (r.include.empty()) source.fail_at("include", "must list at least one name pattern");
  if (source.has("exclude"))
    for (const std::string& s : source.strings("exclude")) r.exclude.push_back(lower(s));
  for (const auto* list : {&r.include, &r.exclude})
    for (const std::string& s : *list)
      if (s.empty()) source.fail_at(list == &r.include ? "include" : "exclude", "patterns must not be empty");

  if (root.has("placement")) {
    const TomlReader placement = root.sub("placement");
    placement.allow_only({"max_size", "held_out"});
    if (placement.has("max_size")) {
      const std::vector<double> m = placement.numbers("max_size", 3);
      for (double v : m)
        if (!(v > 0 && v <= 100)) placement.fail_at("max_size", "each size must lie in (0, 100] m");
      r.max_size = Eigen::Vector3d(m[0], m[1], m[2]);
    }
    r.held_out = static_cast<int>(placement.integer_in("held_out", 0, 0, 1e6));
    if (r.held_out == 1) placement.fail_at("held_out", "1 would hold out every piece (0: none, k >= 2: every k-th)");
  }
  if (root.has("samples")) {
    const TomlReader s = root.sub("samples");
    s.allow_only({"near", "volume", "surface", "near_sigma", "far_sigma", "padding", "seed"});
    sdf::ShapeSampleSettings& o = r.sampling;
    o.near = static_cast<int>(s.integer_in("near", o.near, 0, 1e7));
    o.volume = static_cast<int>(s.integer_in("volume", o.volume, 0, 1e7));
    o.surface = static_cast<int>(s.integer_in("surface", o.surface, 0, 1e7));
    o.near_sigma = s.number_in("near_sigma", o.near_sigma, 1e-6, 10);
    o.far_sigma = s.number_in("far_sigma", o.far_sigma, 1e-6, 10);
    o.padding = s.number_in("padding", o.padding, 1e-6, 10);
    o.seed = static_cast<std::uint64_t>(s.integer_in("seed", static_cast<std::int64_t>(o.seed), 0, 9.0e15));
    if (o.near + o.volume == 0) s.fail_at("near", "near + volume must be positive");
  }
  return r;
}

bool selects(const SdfFamilyRecipe& r, const std::string& name) {
  const std::string n = lower(name);
  const auto in = [&](const std::vector<std::string>& patterns) {
    return std::any_of(patterns.begin(), patterns.end(), [&](const std::string& p) { return n.find(p) != std::string::npos; });
  };
  return in(r.include) && !in(r.exclude);
}

}  // namespace surfsup::apps
