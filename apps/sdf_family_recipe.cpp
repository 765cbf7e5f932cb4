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
  root.allow_only({"family", "source", "placement", "samples", "network", "training", "output"});
  SdfFamilyRecipe r;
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
    s.allow_only({"near", "volume", "surface", "near_sigma", "far_sigma", "padding", "min_thickness", "domain", "seed"});
    sdf::ShapeSampleSettings& o = r.sampling;
    o.near = static_cast<int>(s.integer_in("near", o.near, 0, 1e7));
    o.volume = static_cast<int>(s.integer_in("volume", o.volume, 0, 1e7));
    o.surface = static_cast<int>(s.integer_in("surface", o.surface, 0, 1e7));
    o.near_sigma = s.number_in("near_sigma", o.near_sigma, 1e-6, 10);
    o.far_sigma = s.number_in("far_sigma", o.far_sigma, 1e-6, 10);
    o.padding = s.number_in("padding", o.padding, 1e-6, 10);
    o.min_thickness = s.number_in("min_thickness", o.min_thickness, 0, 1);
    o.domain = static_cast<int>(s.integer_in("domain", o.domain, 0, 1e7));
    o.seed = static_cast<std::uint64_t>(s.integer_in("seed", static_cast<std::int64_t>(o.seed), 0, 9.0e15));
    if (o.near + o.volume == 0) s.fail_at("near", "near + volume must be positive");
  }
  sdf::DeepSdfFitSettings& f = r.fit;
  if (root.has("network")) {
    const TomlReader n = root.sub("network");
    n.allow_only({"width", "depth", "code_dim", "omega"});
    f.width = static_cast<int>(n.integer_in("width", f.width, 1, 4096));
    f.depth = static_cast<int>(n.integer_in("depth", f.depth, 1, 32));
    f.code_dim = static_cast<int>(n.integer_in("code_dim", f.code_dim, 1, 1024));
    f.first_omega = f.hidden_omega = n.number_in("omega", f.first_omega, 1e-3, 1e3);
  }
  if (root.has("training")) {
    const TomlReader t = root.sub("training");
    t.allow_only({"steps", "shapes_per_batch", "points_per_shape", "clamp", "code_reg", "code_init_std", "learning_rate",
                  "seed", "checkpoint_every", "reconstruction_steps", "reconstruction_lr"});
    f.steps = static_cast<int>(t.integer_in("steps", f.steps, 0, 1e8));
    f.shapes_per_batch = static_cast<int>(t.integer_in("shapes_per_batch", f.shapes_per_batch, 1, 1e5));
    f.points_per_shape = static_cast<int>(t.integer_in("points_per_shape", f.points_per_shape, 1, 1e7));
    f.clamp = t.number_in("clamp", f.clamp, 1e-6, 100);
    f.code_reg = t.number_in("code_reg", f.code_reg, 0, 1e6);
    f.code_init_std = t.number_in("code_init_std", f.code_init_std, 0, 10);
    f.seed = static_cast<std::uint64_t>(t.integer_in("seed", static_cast<std::int64_t>(f.seed), 0, 9.0e15));
    if (t.has("learning_rate")) {
      const TomlReader lr = t.sub("learning_rate");
      lr.allow_only({"initial", "final", "decay"});
      f.lr_initial = lr.number_in("initial", f.lr_initial, 1e-12, 10);
      f.lr_final = lr.number_in("final", f.lr_final, 1e-12, 10);
      f.lr_decay = lr.number_in("decay", f.lr_decay, 1e-12, 1);
    }
    r.checkpoint_every = static_cast<int>(t.integer_in("checkpoint_every", r.checkpoint_every, 1, 1e8));
    r.reconstruction_steps = static_cast<int>(t.integer_in("reconstruction_steps", r.reconstruction_steps, 0, 1e7));
    r.reconstruction_lr = t.number_in("reconstruction_lr", r.reconstruction_lr, 1e-12, 10);
  }
  if (root.has("output")) {
    const TomlReader o = root.sub("output");
    o.allow_only({"family", "report", "report_resolution"});
    r.family_file = o.string("family");
    r.report_dir = o.string("report");
    r.report_resolution = static_cast<int>(o.integer_in("report_resolution", r.report_resolution, 16, 1024));
    if (r.family_file.empty()) o.fail_at("family", "must name the family file to write");
    if (r.report_dir.empty()) o.fail_at("report", "must name the report folder");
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
