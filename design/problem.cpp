#include "design/problem.h"

#include <cctype>
#include <cmath>
#include <random>
#include <regex>
#include <sstream>

#include <fmt/format.h>

#include "core/atomic_path.h"
#include "core/error.h"
#include "core/resources.h"
#include "core/toml_reader.h"
#include "design/objectives.h"
#include "model/model.h"
#include "sdf/deep_sdf_shape.h"
#include "sdf/surface_toml.h"
#include "sph/trajectory.h"

namespace surfsup::design {
namespace {

Eigen::Vector3d vec3(const TomlReader& t, std::string_view key) {
  const std::vector<double> v = t.numbers(key, 3);
  const Eigen::Vector3d out(v[0], v[1], v[2]);
  if (!out.allFinite()) t.fail_at(key, "values must be finite");
  return out;
}

std::string loc_of(const TomlReader& t, std::string_view key) {
  const toml::node* n = key.empty() ? nullptr : t.table().get(key);
  return where(n ? *n : static_cast<const toml::node&>(t.table()), t.file());
}

// The frames of a term: an array of integers (default [-1], the last frame).
std::vector<int> read_frames(const TomlReader& t) {
  if (!t.has("frames")) return {-1};
  const toml::array* a = t.table().get("frames")->as_array();
  if (!a || a->empty()) t.fail_at("frames", "expected a non-empty array of integers (frame indices)");
  std::vector<int> out;
  for (const auto& n : *a) {
    auto v = n.as_integer();
    if (!v) t.fail_at("frames", "expected integers (frame indices; negative count from the end)");
    out.push_back(static_cast<int>(v->get()));
  }
  return out;
}

TermSpec read_term(const TomlReader& t, int steps, std::vector<std::string> extra_keys) {
  TermSpec s;
  s.type = t.string("type");
  s.weight = t.number_or("weight", 1.0);
  if (!std::isfinite(s.weight)) t.fail_at("weight", "must be finite");
  s.frames = read_frames(t);
  s.table = t.table();  // node copies keep their source regions
  s.file = t.file();
  s.path = t.path();
  make_frame_term(s, extra_keys);  // checks the term's own keys now
  try {
    resolve_frames(s.frames, steps);
  } catch (const Error& e) {
    t.fail_at("frames", e.what());
  }
  return s;
}

bool valid_name(const std::string& n) {
  if (n.empty()) return false;
  for (char c : n)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-')) return false;
  return true;
}

OptionValue read_option(const TomlReader& o, const std::string& key, const toml::node& n) {
  OptionValue v;
  v.key = key;
  v.where = where(n, o.file());
  v.path = o.key_path(key);
  if (auto d = n.as_floating_point()) v.value = d->get();
  else if (auto i = n.as_integer()) v.value = i->get();
  else if (auto b = n.as_boolean()) v.value = b->get();
  else if (auto s = n.as_string()) v.value = s->get();
  else o.fail_at(key, "backend options are numbers, integers, booleans or strings");
  return v;
}

void parse_scene(const TomlReader& root, Problem& p) {
  const TomlReader s = root.sub("scene");
  s.allow_only({"container", "steps", "dt", "particle_radius", "fluid", "particles", "particles_frame", "surfaces", "sph",
                "ensemble", "ensemble_jitter"});
  SceneSpec& sc = p.scene;
  sc.where = loc_of(root, "scene");
  const TomlReader c = s.sub("container");
  c.allow_only({"min", "max"});
  sc.container.lo = vec3(c, "min");
  sc.container.hi = vec3(c, "max");
  if (!((sc.container.hi - sc.container.lo).array() > 0.0).all()) c.fail_at("max", "must exceed min on every axis");
  const std::int64_t steps = s.integer("steps");
  s.check_range("steps", static_cast<double>(steps), 1, 100000);
  sc.steps = static_cast<int>(steps);
  sc.dt = s.number_in("dt", sc.dt, 1e-5, 1.0);
  sc.particle_radius = s.number_in("particle_radius", sc.particle_radius, 1e-4, 1.0);

  const std::int64_t ensemble = s.integer_or("ensemble", 1);
  s.check_range("ensemble", static_cast<double>(ensemble), 1, 1024);
  sc.ensemble = static_cast<int>(ensemble);
  // A fifth of a radius: the copies' lattices stay lattices (spacing 2r), yet after an impact the
  // chaotic splash differs between them (what the average is for).
  sc.ensemble_jitter = s.number_in("ensemble_jitter", 0.2 * sc.particle_radius, 0.0, sc.particle_radius);
  sc.ensemble_seed = static_cast<std::uint64_t>(p.seed);

  if (s.has("fluid") == s.has("particles"))
    s.fail_at(s.has("fluid") ? "particles" : "fluid",
              "give either [[scene.fluid]] blocks or particles = \"<trajectory.h5>\", not both and not neither");
  if (s.has("particles")) {
    const std::string path = s.string("particles");
    const std::int64_t frame = s.integer_or("particles_frame", 0);
    sph::Trajectory tr;
    try {
      tr = sph::read_trajectory(path);
    } catch (const Error& e) {
      s.fail_at("particles", e.what());
    }
    if (frame < 0 || frame >= tr.num_frames())
      s.fail_at("particles_frame", fmt::format("frame {} is outside the trajectory's 0..{}", frame, tr.num_frames() - 1));
    if (std::abs(tr.settings.particle_radius - sc.particle_radius) > 1e-9)
      s.fail_at("particles", fmt::format("the trajectory's particle radius {} m differs from scene.particle_radius {} m",
                                         tr.settings.particle_radius, sc.particle_radius));
    const auto n = static_cast<Eigen::Index>(tr.num_particles());
    const auto at = [&](std::int64_t f) {
      Positions x(n, 3);
      const float* d = tr.positions.data.data() + static_cast<std::size_t>(f) * static_cast<std::size_t>(n) * 3;
      for (Eigen::Index i = 0; i < n; ++i) x.row(i) << d[3 * i], d[3 * i + 1], d[3 * i + 2];
      return x;
    };
    Positions x = at(frame);
    Positions v = Positions::Zero(n, 3);
    if (frame > 0) v = (x - at(frame - 1)) / (tr.times[static_cast<std::size_t>(frame)] - tr.times[static_cast<std::size_t>(frame - 1)]);
    for (Eigen::Index i = 0; i < n; ++i)
      if ((x.row(i).transpose().array() < sc.container.lo.array()).any() || (x.row(i).transpose().array() > sc.container.hi.array()).any())
        s.fail_at("particles", fmt::format("particle {} of frame {} lies outside the container", i, frame));
    sc.particles = x;
    sc.particle_velocities = v;
  } else if (s.has("particles_frame")) {
    s.fail_at("particles_frame", "only with particles = \"<trajectory.h5>\"");
  }
  for (const TomlReader& b : s.has("fluid") ? s.subs("fluid") : std::vector<TomlReader>{})
    sc.fluid.push_back(sph::parse_fluid_block(b, sc.particle_radius, sc.container));
  if (s.has("surfaces"))
    for (const TomlReader& t : s.subs("surfaces")) sc.fixed_surfaces_toml.push_back(sdf::surface_to_toml(*sdf::parse_surface(t)));

  sph::SolverSettings& st = sc.sph;
  st.particle_radius = sc.particle_radius;
  st.frame_dt = sc.dt;
  st.min_dt = std::min(st.min_dt, 0.5 * st.frame_dt);
  if (s.has("sph")) {
    const TomlReader g = s.sub("sph");
    g.allow_only({"viscosity", "artificial_viscosity", "cfl", "max_density_error", "max_divergence_error", "gravity", "boundary",
                  "map_spacing"});
    st.map_spacing = g.number_in("map_spacing", st.map_spacing, 0.0, 1.0);
    sph::read_solver_tolerances(g, st);
  }
  sph::check_container_width(c, sc.container, st);
}

void parse_design(const TomlReader& root, Problem& p) {
  const TomlReader d = root.sub("design");
  d.allow_only({"surface", "parameters", "linear"});
  sdf::SdfPtr surface = sdf::parse_surface(d.sub("surface"));
  const std::vector<sdf::ParamInfo> info = surface->params();
  DesignSpec& ds = p.design;
  if (!d.has("parameters")) d.fail_at("parameters", "missing key: at least one [[design.parameters]] is required");
  Eigen::VectorXd theta = surface->param_values();
  for (const TomlReader& t : d.subs("parameters")) {
    t.allow_only({"name", "value", "lower", "upper", "scale"});
    const std::string name = t.string("name");
    // "prefix*" stands for every parameter whose name starts with prefix, in the surface's order
    // (e.g. "z*": the 32 entries of a DeepSDF code); each keeps its start value, and lower / upper
    // default to the shape's own range (which must then be finite).
    const bool pattern = !name.empty() && name.back() == '*';
    const std::string prefix = pattern ? name.substr(0, name.size() - 1) : name;
    std::vector<std::size_t> matched;
    for (std::size_t i = 0; i < info.size(); ++i)
      if (pattern ? info[i].name.starts_with(prefix) : info[i].name == name) matched.push_back(i);
    if (matched.empty()) {
      std::string list;
      for (const auto& q : info) list += (list.empty() ? "" : ", ") + q.name;
      t.fail_at("name", fmt::format("the surface has no parameter {}'{}' (it has: {})", pattern ? "matching " : "", name, list));
    }
    if (pattern && t.has("value"))
      t.fail_at("value", fmt::format("'{}' names {} parameters: each keeps its start value", name, matched.size()));
    for (const std::size_t i : matched) {
      ParameterSpec ps;
      ps.name = info[i].name;
      ps.sdf_index = static_cast<int>(i);
      for (const ParameterSpec& q : ds.parameters)
        if (q.name == ps.name) t.fail_at("name", fmt::format("parameter '{}' is listed twice", ps.name));
      const sdf::ParamInfo& pi = info[i];
      ps.value = t.number_or("value", pi.value);
      ps.lower = pattern ? t.number_or("lower", pi.lower) : t.number("lower");
      ps.upper = pattern ? t.number_or("upper", pi.upper) : t.number("upper");
      ps.scale = t.number_or("scale", 1.0);
      if (!std::isfinite(ps.lower))
        t.fail_at("lower", pattern && !t.has("lower") ? fmt::format("'{}' has no finite lower bound of its own: give one", ps.name)
                                                      : std::string("must be finite"));
      if (!std::isfinite(ps.upper))
        t.fail_at("upper", pattern && !t.has("upper") ? fmt::format("'{}' has no finite upper bound of its own: give one", ps.name)
                                                      : std::string("must be finite"));
      if (!(ps.lower <= ps.upper))
        t.fail_at("lower", fmt::format("lower bound {} is greater than upper bound {}", ps.lower, ps.upper));
      if (ps.lower < pi.lower || ps.upper > pi.upper)
        t.fail_at(ps.lower < pi.lower ? "lower" : "upper",
                  fmt::format("bounds [{}, {}] exceed the shape's allowed range [{}, {}] for '{}'", ps.lower, ps.upper,
                              pi.lower, pi.upper, ps.name));
      if (!(ps.scale > 0.0) || !std::isfinite(ps.scale)) t.fail_at("scale", fmt::format("must be positive, got {}", ps.scale));
      if (!(ps.value >= ps.lower && ps.value <= ps.upper))
        t.fail_at(t.has("value") ? "value" : "lower",
                  fmt::format("infeasible start: {} = {} is outside the bounds [{}, {}]", ps.name, ps.value, ps.lower, ps.upper));
      theta[ps.sdf_index] = ps.value;
      ds.parameters.push_back(ps);
    }
  }
  // The start must be a valid shape (e.g. funnel r2 < r1).
  try {
    surface->set_params(theta);
  } catch (const Error& e) {
    d.fail_at("parameters", fmt::format("infeasible start: {}", e.what()));
  }
  ds.surface_toml = sdf::surface_to_toml(*surface);

  std::vector<std::string> names;
  for (const auto& q : ds.parameters) names.push_back(q.name);
  Eigen::VectorXd x0(static_cast<Eigen::Index>(names.size()));
  for (std::size_t i = 0; i < names.size(); ++i) x0[static_cast<Eigen::Index>(i)] = ds.parameters[i].value;
  if (d.has("linear")) {
    const toml::array* a = d.table().get("linear")->as_array();
    if (!a) d.fail_at("linear", "expected an array of strings such as \"r1 - r2 >= 0.02\"");
    for (std::size_t i = 0; i < a->size(); ++i) {
      auto s = (*a)[i].as_string();
      const std::string loc = where((*a)[i], d.file());
      if (!s) d.fail_at("linear", fmt::format("element {} is not a string", i));
      LinearConstraintSpec lc;
      try {
        lc = parse_linear_constraint(s->get(), names);
      } catch (const Error& e) {
        throw Error(fmt::format("{}: {}[{}]: {}", loc, d.key_path("linear"), i, e.what()));
      }
      lc.where = loc;
      const double lhs = lc.a.dot(x0);
      if (lhs < lc.lower - 1e-12)
        throw Error(fmt::format("{}: {}[{}]: infeasible start: '{}' is violated at the start ({} < {})", loc,
                                d.key_path("linear"), i, lc.text, lhs, lc.lower));
      ds.linear.push_back(lc);
    }
  }
}

// The one DeepSDF node in the surface's tree; otherwise an error at t's `key`: "<what> needs
// exactly one deepsdf surface in [design.surface], found N<hint>".
sdf::DeepSdfShape& sole_deep_sdf_node(sdf::Sdf& surface, const TomlReader& t, const std::string& key,
                                      const std::string& what, const std::string& hint = "") {
  const std::vector<sdf::DeepSdfShape*> found = sdf::deep_sdf_nodes(surface);
  if (found.size() != 1)
    t.fail_at(key, fmt::format("{} needs exactly one deepsdf surface in [design.surface], found {}{}", what, found.size(), hint));
  return *found.front();
}

// The code spread of the one DeepSDF family in the surface's tree (Error otherwise).
double family_code_sigma(sdf::Sdf& surface, const TomlReader& t) {
  const double sigma =
      sole_deep_sdf_node(surface, t, "sigma", "sigma = \"family\"", " (or give sigma as a number)").family().code_sigma;
  if (!(sigma > 0.0)) t.fail_at("sigma", fmt::format("the deepsdf family's code_sigma is {}: give sigma as a number", sigma));
  return sigma;
}

PriorSpec parse_prior(const TomlReader& t, const Problem& p) {
  t.allow_only({"sigma", "mean", "weight", "parameters"});
  PriorSpec prior;
  prior.where = loc_of(t, "");
  const auto* sigma = t.table().get("sigma");
  if (sigma == nullptr) t.fail_at("sigma", "missing key: sigma (a number > 0, or \"family\")");
  if (const auto s = sigma->value<std::string>()) {
    if (*s != "family") t.fail_at("sigma", fmt::format("unknown sigma '{}' (allowed: a number > 0, or \"family\")", *s));
    prior.sigma = family_code_sigma(*p.design.make_surface(), t);
  } else {
    prior.sigma = t.number("sigma");
    if (!(prior.sigma > 0.0) || !std::isfinite(prior.sigma)) t.fail_at("sigma", fmt::format("must be positive, got {}", prior.sigma));
  }
  prior.mean = t.number_or("mean", 0.0);
  if (!std::isfinite(prior.mean)) t.fail_at("mean", "must be finite");
  prior.weight = t.number_in("weight", 1.0, 0.0, std::numeric_limits<double>::max());
  const std::string which = t.string_or("parameters", "*");
  const bool pattern = !which.empty() && which.back() == '*';
  const std::string prefix = pattern ? which.substr(0, which.size() - 1) : which;
  for (std::size_t i = 0; i < p.design.parameters.size(); ++i) {
    const std::string& n = p.design.parameters[i].name;
    if (pattern ? n.starts_with(prefix) : n == which) prior.indices.push_back(static_cast<int>(i));
  }
  if (prior.indices.empty()) {
    std::string list;
    for (const auto& q : p.design.parameters) list += (list.empty() ? "" : ", ") + q.name;
    t.fail_at("parameters", fmt::format("no design parameter {} '{}' (the design parameters: {})",
                                        pattern ? "matches" : "is named", which, list));
  }
  return prior;
}

void parse_objective(const TomlReader& root, Problem& p) {
  const TomlReader o = root.sub("objective");
  o.allow_only({"sense", "terms", "prior"});
  if (o.has("prior")) p.objective.prior = parse_prior(o.sub("prior"), p);
  const std::string sense = o.string_or("sense", "maximize");
  if (sense == "maximize" || sense == "maximise") p.objective.sense = Sense::kMaximize;
  else if (sense == "minimize" || sense == "minimise") p.objective.sense = Sense::kMinimize;
  else o.fail_at("sense", fmt::format("unknown sense '{}' (allowed: maximize, minimize)", sense));
  if (!o.has("terms")) o.fail_at("terms", "missing key: at least one [[objective.terms]] is required");
  for (const TomlReader& t : o.subs("terms")) p.objective.terms.push_back(read_term(t, p.scene.steps, {}));
}

void parse_constraints(const TomlReader& root, Problem& p) {
  if (!root.has("constraints")) return;
  for (const TomlReader& t : root.subs("constraints")) {
    ConstraintSpec c;
    if (t.has("weight")) t.fail_at("weight", "a constraint has no weight (give lower and/or upper)");
    c.term = read_term(t, p.scene.steps, {"lower", "upper"});
    if (t.has("lower")) c.lower = t.number("lower");
    if (t.has("upper")) c.upper = t.number("upper");
    if (!c.lower && !c.upper) t.fail_at("", "a constraint needs lower and/or upper");
    if (c.lower && c.upper && *c.lower > *c.upper)
      t.fail_at("lower", fmt::format("lower bound {} is greater than upper bound {}", *c.lower, *c.upper));
    p.constraints.push_back(std::move(c));
  }
}

void parse_optimizer(const TomlReader& root, Problem& p) {
  OptimizerSpec& os = p.optimizer;
  if (!root.has("optimizer")) root.fail_at("optimizer", "missing key: an [optimizer] table is required");
  const TomlReader o = root.sub("optimizer");
  o.allow_only({"backend", "algorithm", "max_evaluations", "max_seconds", "on_failure", "gradient_check", "gradient",
                "difference_step", "adjoint_horizon", "options"});
  os.where = loc_of(root, "optimizer");
  os.backend = o.string("backend");
  if (os.backend != "nlopt" && os.backend != "ipopt" && os.backend != "ceres")
    o.fail_at("backend", fmt::format("unknown backend '{}' (allowed: nlopt, ipopt, ceres)", os.backend));
  if (os.backend == "nlopt") {
    os.algorithm = o.string("algorithm");
    os.algorithm_where = loc_of(o, "algorithm");
  } else if (o.has("algorithm")) {
    o.fail_at("algorithm", fmt::format("backend {} takes no algorithm (nlopt only)", os.backend));
  }
  const std::int64_t me = o.integer_or("max_evaluations", 0);
  o.check_range("max_evaluations", static_cast<double>(me), 0, 1e7);
  os.max_evaluations = static_cast<int>(me);
  os.max_seconds = o.number_in("max_seconds", 0.0, 0.0, 1e7);
  const std::string pol = o.string_or("on_failure", "backtrack");
  if (pol == "backtrack") os.on_failure = FailurePolicy::kBacktrack;
  else if (pol == "penalty") os.on_failure = FailurePolicy::kPenalty;
  else if (pol == "abort") os.on_failure = FailurePolicy::kAbort;
  else o.fail_at("on_failure", fmt::format("unknown policy '{}' (allowed: backtrack, penalty, abort)", pol));
  os.gradient_check = o.boolean_or("gradient_check", false);
  const std::string grad = o.string_or("gradient", "adjoint");
  if (grad == "adjoint") os.gradient = OptimizerSpec::Gradient::kAdjoint;
  else if (grad == "differences") os.gradient = OptimizerSpec::Gradient::kDifferences;
  else o.fail_at("gradient", fmt::format("unknown gradient '{}' (allowed: adjoint, differences)", grad));
  if (o.has("difference_step") && os.gradient != OptimizerSpec::Gradient::kDifferences)
    o.fail_at("difference_step", "difference_step needs gradient = \"differences\"");
  os.difference_step = o.number_in("difference_step", 0.01, 1e-9, 0.5);
  if (o.has("adjoint_horizon") && os.gradient != OptimizerSpec::Gradient::kAdjoint)
    o.fail_at("adjoint_horizon", "adjoint_horizon needs gradient = \"adjoint\"");
  os.adjoint_horizon = o.number_in("adjoint_horizon", 0.0, 0.0, 1e6);
  if (o.has("options")) {
    const TomlReader opts = o.sub("options");
    for (const auto& [k, n] : opts.table()) os.options.push_back(read_option(opts, std::string(k.str()), n));
  }
}

void parse_sweep(const TomlReader& root, Problem& p) {
  if (!root.has("sweep")) return;
  const TomlReader s = root.sub("sweep");
  s.allow_only({"method", "starts", "points", "designs", "parallel"});
  SweepSpec sw;
  const std::string m = s.string("method");
  const std::size_t dim = p.design.parameters.size();
  if (m == "lhs" || m == "latin_hypercube") {
    sw.method = SweepMethod::kLatinHypercube;
    const std::int64_t n = s.integer("starts");
    s.check_range("starts", static_cast<double>(n), 1, 10000);
    sw.starts = static_cast<int>(n);
  } else if (m == "grid") {
    sw.method = SweepMethod::kGrid;
    const std::int64_t n = s.integer("points");
    s.check_range("points", static_cast<double>(n), 1, 1000);
    sw.points = static_cast<int>(n);
    if (std::pow(static_cast<double>(n), static_cast<double>(dim)) > 10000)
      s.fail_at("points", fmt::format("{}^{} starts is too many (at most 10000)", n, dim));
  } else if (m == "list") {
    sw.method = SweepMethod::kList;
    const toml::array* a = s.has("designs") ? s.table().get("designs")->as_array() : nullptr;
    if (!a || a->empty()) s.fail_at("designs", "expected a non-empty array of designs (arrays of the free parameters)");
    for (std::size_t i = 0; i < a->size(); ++i) {
      if (const auto name = (*a)[i].value<std::string>()) {
        // A training shape of the design's DeepSDF family, by name: the free parameters at the
        // surface with that shape's code (the others at their start values).
        const sdf::SdfPtr surface = p.design.make_surface();
        sdf::DeepSdfShape& node =
            sole_deep_sdf_node(*surface, s, "designs", fmt::format("design {} ('{}') names a shape, which", i, *name));
        try {
          node.set_params(node.family().code_of(*name));
        } catch (const Error& e) {
          s.fail_at("designs", fmt::format("design {}: {}", i, e.what()));
        }
        const Eigen::VectorXd full = surface->param_values();
        Eigen::VectorXd x(static_cast<Eigen::Index>(dim));
        for (std::size_t j = 0; j < dim; ++j) {
          const ParameterSpec& ps = p.design.parameters[j];
          x[static_cast<Eigen::Index>(j)] = full[ps.sdf_index];
          if (!(x[static_cast<Eigen::Index>(j)] >= ps.lower && x[static_cast<Eigen::Index>(j)] <= ps.upper))
            s.fail_at("designs", fmt::format("design {} ('{}'): {} = {} is outside the bounds [{}, {}]", i, *name, ps.name,
                                             x[static_cast<Eigen::Index>(j)], ps.lower, ps.upper));
        }
        sw.designs.push_back(x);
        sw.labels.push_back(*name);
        continue;
      }
      const toml::array* r = (*a)[i].as_array();
      if (!r || r->size() != dim)
        s.fail_at("designs", fmt::format("design {} must be an array of {} numbers (the free parameters), or the name of "
                                         "a training shape of the design's deepsdf family", i, dim));
      Eigen::VectorXd x(static_cast<Eigen::Index>(dim));
      for (std::size_t j = 0; j < dim; ++j) {
        auto v = (*r)[j].value<double>();
        if (!v) s.fail_at("designs", fmt::format("design {}, element {}: expected a number", i, j));
        const ParameterSpec& ps = p.design.parameters[j];
        if (!(*v >= ps.lower && *v <= ps.upper))
          s.fail_at("designs", fmt::format("design {}: {} = {} is outside the bounds [{}, {}]", i, ps.name, *v, ps.lower, ps.upper));
        x[static_cast<Eigen::Index>(j)] = *v;
      }
      sw.designs.push_back(x);
      sw.labels.emplace_back();
    }
  } else {
    s.fail_at("method", fmt::format("unknown sweep method '{}' (allowed: lhs, grid, list)", m));
  }
  if (sw.method != SweepMethod::kLatinHypercube && s.has("starts")) s.fail_at("starts", "only for method = \"lhs\"");
  if (sw.method != SweepMethod::kGrid && s.has("points")) s.fail_at("points", "only for method = \"grid\"");
  if (sw.method != SweepMethod::kList && s.has("designs")) s.fail_at("designs", "only for method = \"list\"");
  const std::int64_t par = s.integer_or("parallel", 2);
  s.check_range("parallel", static_cast<double>(par), 1, 64);
  sw.parallel = static_cast<int>(par);
  p.sweep = sw;
}

void parse_output(const TomlReader& root, Problem& p) {
  OutputSpec& o = p.output;
  o.dir = std::filesystem::path("results") / p.name;
  if (!root.has("output")) return;
  const TomlReader t = root.sub("output");
  t.allow_only({"dir", "vtk", "png", "verify_sph", "png_frames", "mesh_resolution", "metrics"});
  if (t.has("dir")) o.dir = t.string("dir");
  o.vtk = t.boolean_or("vtk", o.vtk);
  o.png = t.boolean_or("png", o.png);
  o.verify_sph = t.boolean_or("verify_sph", o.verify_sph);
  o.png_frames = static_cast<int>(t.integer_in("png_frames", o.png_frames, 1, 100));
  o.mesh_resolution = static_cast<int>(t.integer_in("mesh_resolution", o.mesh_resolution, 8, 1024));
  if (t.has("metrics"))
    for (const TomlReader& m : t.subs("metrics")) {
      if (m.has("weight")) m.fail_at("weight", "a metric has no weight");
      const std::string name = m.string("name");
      for (const auto& [n, spec] : o.metrics)
        if (n == name) m.fail_at("name", fmt::format("metric '{}' is listed twice", name));
      o.metrics.emplace_back(name, read_term(m, p.scene.steps, {"name", "sense"}));
      std::optional<Sense> sense;
      if (m.has("sense")) {
        const std::string v = m.string("sense");
        if (v == "maximize" || v == "maximise") sense = Sense::kMaximize;
        else if (v == "minimize" || v == "minimise") sense = Sense::kMinimize;
        else m.fail_at("sense", fmt::format("unknown sense '{}' (allowed: maximize, minimize)", v));
      }
      o.metric_sense.push_back(sense);
    }
}

}  // namespace

const char* to_string(Sense s) { return s == Sense::kMaximize ? "maximize" : "minimize"; }

const char* to_string(FailurePolicy p) {
  switch (p) {
    case FailurePolicy::kBacktrack: return "backtrack";
    case FailurePolicy::kPenalty: return "penalty";
    case FailurePolicy::kAbort: return "abort";
  }
  return "?";
}

const char* to_string(SweepMethod m) {
  switch (m) {
    case SweepMethod::kLatinHypercube: return "lhs";
    case SweepMethod::kGrid: return "grid";
    case SweepMethod::kList: return "list";
  }
  return "?";
}

std::string OptionValue::to_string() const {
  return std::visit(
      [](const auto& v) -> std::string {
        using V = std::decay_t<decltype(v)>;
        if constexpr (std::is_same_v<V, std::string>) return "\"" + v + "\"";
        else if constexpr (std::is_same_v<V, bool>) return v ? "true" : "false";
        else return fmt::format("{}", v);
      },
      value);
}

sdf::SdfPtr DesignSpec::make_surface() const {
  const toml::table doc = parse_toml(surface_toml, "design surface");
  return sdf::parse_surface(TomlReader(*doc["surface"].as_table(), "design surface", "surface"));
}

double PriorSpec::log_density(const Eigen::VectorXd& theta, Eigen::VectorXd* grad) const {
  double sum = 0.0;
  const double inv_var = 1.0 / (sigma * sigma);
  for (const int i : indices) {
    const double d = theta[i] - mean;
    sum += d * d;
    if (grad != nullptr) (*grad)[i] -= weight * d * inv_var;
  }
  return -0.5 * weight * sum * inv_var;
}

double ObjectiveSpec::prior_term(const Eigen::VectorXd& theta, Eigen::VectorXd* grad) const {
  if (!prior) return 0.0;
  const double sign = sense == Sense::kMaximize ? 1.0 : -1.0;
  Eigen::VectorXd g = Eigen::VectorXd::Zero(theta.size());
  const double v = sign * prior->log_density(theta, grad != nullptr ? &g : nullptr);
  if (grad != nullptr) *grad += sign * g;
  return v;
}

Eigen::VectorXd Problem::start() const {
  Eigen::VectorXd x(static_cast<Eigen::Index>(design.parameters.size()));
  for (std::size_t i = 0; i < design.parameters.size(); ++i) x[static_cast<Eigen::Index>(i)] = design.parameters[i].value;
  return x;
}

LinearConstraintSpec parse_linear_constraint(const std::string& text, const std::vector<std::string>& names) {
  LinearConstraintSpec out;
  out.text = text;
  out.a = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(names.size()));
  std::size_t op = text.find(">=");
  bool ge = true;
  if (op == std::string::npos) {
    op = text.find("<=");
    ge = false;
  }
  if (op == std::string::npos || text.find(">=", op + 2) != std::string::npos || text.find("<=", op + 2) != std::string::npos)
    fail("'{}': expected one '>=' or '<=' (e.g. \"r1 - r2 >= 0.02\")", text);
  const std::string lhs = text.substr(0, op), rhs = text.substr(op + 2);
  // Right side: a number.
  double c = 0;
  {
    std::istringstream in(rhs);
    if (!(in >> c)) fail("'{}': the right side must be a number", text);
    std::string rest;
    if (in >> rest) fail("'{}': the right side must be a number (got '{}')", text, rhs);
  }
  // Left side: [+|-] [number [*]] name ...
  static const std::regex term(R"(\s*([+-])?\s*(?:([0-9]*\.?[0-9]+(?:[eE][+-]?[0-9]+)?)\s*\*?\s*)?([A-Za-z_][A-Za-z0-9_.]*)\s*)");
  std::size_t at = 0;
  int count = 0;
  while (at < lhs.size()) {
    if (std::all_of(lhs.begin() + static_cast<std::ptrdiff_t>(at), lhs.end(), [](char ch) { return std::isspace(static_cast<unsigned char>(ch)); }))
      break;
    std::smatch m;
    const std::string rest = lhs.substr(at);
    if (!std::regex_search(rest, m, term, std::regex_constants::match_continuous))
      fail("'{}': cannot read '{}' (terms are [coefficient [*]] name, joined by + or -)", text, rest);
    if (count > 0 && !m[1].matched) fail("'{}': expected + or - before '{}'", text, m[3].str());
    const double sign = m[1].matched && m[1].str() == "-" ? -1.0 : 1.0;
    const double coef = m[2].matched ? std::stod(m[2].str()) : 1.0;
    const std::string name = m[3].str();
    const auto it = std::find(names.begin(), names.end(), name);
    if (it == names.end()) {
      std::string list;
      for (const auto& n : names) list += (list.empty() ? "" : ", ") + n;
      fail("'{}': '{}' is not a free parameter (free: {})", text, name, list);
    }
    out.a[it - names.begin()] += sign * coef;
    at += static_cast<std::size_t>(m.length(0));
    ++count;
  }
  if (count == 0) fail("'{}': the left side names no parameter", text);
  if (ge) {
    out.lower = c;
  } else {
    out.a = -out.a;
    out.lower = -c;
  }
  return out;
}

Problem parse_problem(const toml::table& doc, const std::string& file, const std::string& text) {
  const TomlReader root(doc, file, "");
  root.allow_only({"schema_version", "name", "seed", "model", "scene", "design", "objective", "constraints",
                   "optimizer", "sweep", "output"});
  Problem p;
  p.file = file;
  p.text = text;
  const std::int64_t version = root.integer("schema_version");
  if (version != kProblemSchemaVersion)
    root.fail_at("schema_version", fmt::format("unsupported schema_version {} (this surfsup reads {})", version,
                                               kProblemSchemaVersion));
  p.name = root.string("name");
  if (!valid_name(p.name)) root.fail_at("name", "use letters, digits, '_' and '-' only (it names results/<name>/)");
  p.seed = root.integer_or("seed", 0);
  const TomlReader m = root.sub("model");
  m.allow_only({"checkpoint"});
  p.checkpoint = m.string("checkpoint");
  p.checkpoint_where = loc_of(m, "checkpoint");
  parse_scene(root, p);
  parse_design(root, p);
  parse_objective(root, p);
  parse_constraints(root, p);
  parse_optimizer(root, p);
  parse_sweep(root, p);
  parse_output(root, p);
  return p;
}

Problem parse_problem_text(const std::string& text, const std::string& source) {
  const toml::table doc = parse_toml(text, source);
  return parse_problem(doc, source, text);
}

Problem parse_problem_file(const std::filesystem::path& path) {
  if (!std::filesystem::exists(path)) fail("{}: no such file", path.string());
  return parse_problem_text(read_file(path), path.string());
}

void check_against_model(const Problem& p, const model::ModelConfig& config) {
  const SceneSpec& s = p.scene;
  const auto differs = [](double a, double b) { return std::abs(a - b) > 1e-9 * std::max(std::abs(a), std::abs(b)); };
  if (differs(s.particle_radius, config.particle_radius))
    fail("{}: scene.particle_radius: {} m does not match the model's particle radius {} m ({})", s.where,
         s.particle_radius, config.particle_radius, p.checkpoint.string());
  if (differs(s.dt, config.dt))
    fail("{}: scene.dt: {} s does not match the model's frame spacing {} s ({})", s.where, s.dt, config.dt,
         p.checkpoint.string());
  if (config.features.wall_features) {
    const Eigen::Vector3d lo = config.features.container_lo, hi = config.features.container_hi;
    if ((s.container.lo - lo).cwiseAbs().maxCoeff() > 1e-9 || (s.container.hi - hi).cwiseAbs().maxCoeff() > 1e-9)
      fail("{}: scene.container: [{}, {}, {}]..[{}, {}, {}] differs from the container the model was trained in "
           "[{}, {}, {}]..[{}, {}, {}] (its wall features) ({})",
           s.where, s.container.lo.x(), s.container.lo.y(), s.container.lo.z(), s.container.hi.x(), s.container.hi.y(),
           s.container.hi.z(), lo.x(), lo.y(), lo.z(), hi.x(), hi.y(), hi.z(), p.checkpoint.string());
  }
  // Limits before work: the adjoint rollout keeps every state (24 B per particle and step, per
  // ensemble copy) beside one step's workspaces, about 256 kB per particle at L = 64, M = 5
  // (results/bench/adjoint.md: 559 MB for 2,197 particles), scaling with L M; the SPH check
  // holds its solver state and trajectory.
  const double n = s.particles ? static_cast<double>(s.particles->rows()) : sph::scene_particle_count(s.fluid, s.particle_radius);
  const double steps = s.steps;
  const double workspace = 256e3 * (static_cast<double>(config.gnn.latent) / 64.0) * (config.gnn.message_passing / 5.0);
  const double adjoint = n * (24.0 * (steps + 1) * s.ensemble + workspace);
  const double sph_check = sph::simulation_bytes(n, steps);
  check_fits_in_memory(std::max(adjoint, sph_check), fmt::format("{}: the problem", s.where),
                       fmt::format("{:.3g} particles, {} steps, ensemble {}: the adjoint rollout's states and the "
                                   "network's workspaces of a model of latent {} and {} message-passing steps",
                                   n, s.steps, s.ensemble, config.gnn.latent, config.gnn.message_passing));
}

SphSceneParts sph_scene_parts(const SceneSpec& scene, sdf::SdfPtr design_surface) {
  SphSceneParts out;
  out.container = scene.container;
  for (const std::string& t : scene.fixed_surfaces_toml) {
    const toml::table doc = parse_toml(t, "fixed surface");
    out.surfaces.push_back(sdf::parse_surface(TomlReader(*doc["surface"].as_table(), "fixed surface", "surface")));
  }
  if (design_surface) out.surfaces.push_back(std::move(design_surface));
  return out;
}

void initial_state(const SceneSpec& scene, Positions& x, Positions& v, int copy) {
  if (copy < 0 || copy >= scene.ensemble)
    fail("initial_state: ensemble copy {} is outside 0..{}", copy, scene.ensemble - 1);
  if (scene.particles) {
    x = *scene.particles;
    v = *scene.particle_velocities;
  } else {
    sph::blocks_initial_state(scene.fluid, scene.particle_radius, x, v);
  }
  if (copy == 0) return;
  std::mt19937_64 rng(scene.ensemble_seed * 0x9E3779B97F4A7C15ull + static_cast<std::uint64_t>(copy));
  std::uniform_real_distribution<double> u(-scene.ensemble_jitter, scene.ensemble_jitter);
  for (Eigen::Index i = 0; i < x.rows(); ++i)
    for (int a = 0; a < 3; ++a) x(i, a) += u(rng);
}

}  // namespace surfsup::design
