#pragma once
// Design problem files (problems/*.toml, DESIGN.md "design/"): what to simulate, which shape
// parameters are free, what to optimise and how. Every key is listed here; unknown keys, wrong
// types, missing keys, inverted bounds and infeasible starts are errors naming
// file:line:column, the key path and the reason (core/toml_reader.h).
//
//   schema_version = 1                  # required, must be 1
//   name = "funnel"                     # required: [A-Za-z0-9_-]+, names results/<name>/
//   seed = 0                            # optional (sweeps, tie-breaks)
//
//   [model]
//   checkpoint = "results/models/surfsup-small.h5"   # relative to the working directory
//
//   [scene]
//   container = { min = [0, 0, 0], max = [1, 1, 2] }
//   steps = 75                          # model steps (= frames after the initial one)
//   dt = 0.005                          # frame spacing (s); must equal the model's
//   particle_radius = 0.025             # m; must equal the model's
//   [[scene.fluid]]                     # one or more blocks (lattice of spacing 2r), as sph/scene.h
//   min = [0.35, 0.35, 0.75]
//   max = [0.65, 0.65, 0.95]
//   velocity = [0, 0, 0]                # optional, m/s
//   particles = "data/x/test/0000.h5"   # instead of [[scene.fluid]]: the particles of an SPH
//   particles_frame = 0                 # trajectory file (sph/trajectory.h) at this frame, with
//                                       # velocities from the frame before (zero at frame 0)
//   [[scene.surfaces]]                  # optional fixed surfaces (SDF trees, sdf/surface_toml.h)
//   ensemble = 1                        # optional: K copies of the initial state, J and gradients
//   ensemble_jitter = 0.005             # averaged over them (model and SPH alike); copy 0 is the
//                                       # state as written, copy k >= 1 moves every particle by
//                                       # U(-a, a) per axis, a = ensemble_jitter (m, default 0.2 r),
//                                       # seeded by (seed, k). K = 1 is bitwise the single rollout.
//   [scene.sph]                         # optional ground-truth settings used to verify designs
//   viscosity = 0.01, artificial_viscosity = 2.0, cfl = 0.4, max_density_error = 1e-4, max_divergence_error = 1e-3,
//   gravity = [0, 0, -9.81], map_spacing = 0 (volume-map nodes, m; 0 = r; coarser is cheaper)
//
//   [design]
//   surface = { type = "funnel", R = 0.3, H = 0.3, r1 = 0.12, r2 = 0.05,
//               transform = { translate = [0.5, 0.5, 0.35] } }   # any surface tree
//   linear = ["r1 - r2 >= 0.02"]        # optional linear constraints in the parameter names
//   [[design.parameters]]               # the free parameters, in optimiser order
//   name = "r1"                         # an Sdf parameter name (`surfsup mesh` lists them)
//   value = 0.12                        # optional: start (default: the surface's value)
//   lower = 0.06                        # required, within the shape's own bounds
//   upper = 0.28                        # required, >= lower
//   scale = 0.1                         # optional (default 1): the optimiser sees theta / scale
//
//   [objective]
//   sense = "maximize"                  # or "minimize"
//   [[objective.terms]]                 # J = sum_k weight_k * term_k (design/objectives.h)
//   type = "ground_gaussian"            # | "gaussian" | "box_fraction"
//   weight = 1.0
//   frames = [-1]                       # frame indices, 0 = initial, negative from the end
//   ... the term's own keys (design/objectives.h)
//
//   [[constraints]]                     # optional rollout constraints: a term with bounds
//   type = "box_fraction", min = [..], max = [..], frames = [-1]
//   lower = 0.5                         # and/or upper
//
//   [optimizer]
//   backend = "nlopt"                   # | "ipopt" | "ceres"
//   algorithm = "LD_MMA"                # nlopt only: LD_MMA LD_CCSAQ LD_SLSQP LD_LBFGS LN_COBYLA LN_BOBYQA
//   max_evaluations = 40                # 0 = no limit
//   max_seconds = 0                     # 0 = no limit (wall clock of the optimisation)
//   on_failure = "backtrack"            # | "penalty" | "abort" (design/objective.h)
//   gradient_check = false              # adjoint vs central differences at the start
//   gradient = "adjoint"                # | "differences": central differences of J at a design
//   difference_step = 0.01              #   step, this fraction of each range (design/difference_gradient.h)
//   adjoint_horizon = 0                 # adjoint only: frames H > 0 damp the adjoint by exp(-1/H) per
//                                       #   frame a path spans (model::AdjointOptions::damping); 0 = exact
//   [optimizer.options]                 # passed to the backend; validated by it
//   xtol_rel = 1e-4
//
//   [sweep]                             # optional: several starts (design/sweep.h)
//   method = "lhs"                      # | "grid" | "list"
//   starts = 8                          # lhs
//   points = 3                          # grid: per parameter
//   designs = [[0.1, 0.05], ...]        # list: values of the free parameters per start
//   parallel = 2                        # starts run at once
//
//   [output]                            # optional
//   dir = "results/funnel"              # default results/<name>
//   vtk = true, png = true, verify_sph = true
//   png_frames = 4                      # frames pictured per rollout
//   mesh_resolution = 96                # marching-cubes cells along the longest side
//   [[output.metrics]]                  # optional: terms reported (not optimised) for the initial
//   name = "held"                       # and final designs under the model and under SPH, e.g.
//   type = "box_fraction", min = [..], max = [..], frames = [-1]   # the water a bowl holds
//   sense = "maximize"                  # optional: which way is better (judged in the report)
//
// Parsing builds everything that does not need the model or a backend: checks against the model
// (radius, dt, container) are check_against_model(), and optimiser options are validated by the
// backend (design/optimizers.h, load_problem there does both).
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include <Eigen/Core>
#include <toml++/toml.h>

#include "sdf/sdf.h"
#include "sph/dfsph.h"
#include "sph/scene.h"

namespace surfsup::model {
struct ModelConfig;
}

namespace surfsup::design {

inline constexpr int kProblemSchemaVersion = 1;

using FluidBlockSpec = sph::FluidBlock;  // min, max, velocity (m/s)

struct SceneSpec {
  sdf::Aabb container;
  int steps = 0;
  double dt = 0.005;
  double particle_radius = 0.025;
  std::vector<FluidBlockSpec> fluid;
  // From a trajectory file (instead of fluid blocks): positions (m) and velocities (m/s).
  std::optional<Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>> particles, particle_velocities;
  std::vector<std::string> fixed_surfaces_toml;  // "[surface]" text per fixed surface
  int ensemble = 1;                              // copies of the initial state (>= 1)
  double ensemble_jitter = 0.0;                  // m, per-axis half-width of the copies' jitter
  std::uint64_t ensemble_seed = 0;               // the problem's seed
  sph::SolverSettings sph;                       // ground truth for verification (radius, dt set)
  std::string where;                             // "file:line:col" of [scene]
};

struct ParameterSpec {
  std::string name;
  int sdf_index = -1;  // into the design surface's flat parameter list
  double value = 0.0, lower = 0.0, upper = 0.0, scale = 1.0;
};

// a . theta >= lower (theta: the free parameters in ParameterSpec order, physical units).
struct LinearConstraintSpec {
  Eigen::VectorXd a;
  double lower = 0.0;
  std::string text;   // as written
  std::string where;  // location of the string
};

struct DesignSpec {
  std::string surface_toml;  // "[surface]" text of the design surface at its start values
  std::vector<ParameterSpec> parameters;
  std::vector<LinearConstraintSpec> linear;
  // A fresh SDF of the design surface (its own copy: set_params mutates it).
  sdf::SdfPtr make_surface() const;
};

// One term of an objective or constraint: `type` and its keys (validated by the term factory,
// design/objectives.h). The table is kept to build the term with located errors.
struct TermSpec {
  std::string type;
  double weight = 1.0;
  std::vector<int> frames;  // as written (negative from the end)
  toml::table table;
  std::string file, path;   // for located errors
};

enum class Sense { kMinimize, kMaximize };
const char* to_string(Sense s);

// [objective.prior]: a Gaussian log-prior on design parameters (DeepSDF: keep the latent code
// where the family's training codes are, Park et al. 2019),
//   log p(theta) = -weight sum_{i in indices} (theta_i - mean)^2 / (2 sigma^2),
// added to J in the problem's sense (maximize: J + log p; minimize: J - log p), so every backend,
// sweep and landscape optimises the same function. TOML: sigma = s (> 0) or "family" (the
// code_sigma of the design surface's one DeepSDF family: the spread of its training codes),
// mean = 0, weight = 1 (>= 0), parameters = "name" or "prefix*" (default: every design parameter).
struct PriorSpec {
  double sigma = 1.0, mean = 0.0, weight = 1.0;
  std::vector<int> indices;  // into DesignSpec::parameters, ascending
  std::string where;         // of [objective.prior]
  // log p at theta (the design parameters, physical units); if grad is not null, d log p / dtheta
  // is added to it (size: the number of design parameters).
  double log_density(const Eigen::VectorXd& theta, Eigen::VectorXd* grad) const;
};

struct ObjectiveSpec {
  Sense sense = Sense::kMaximize;
  std::vector<TermSpec> terms;
  std::optional<PriorSpec> prior;
  // What the prior adds to J at theta: +log p when maximising, -log p when minimising, 0 without
  // one; if grad is not null its gradient is added to it. The learned (design/rollout_evaluator.h)
  // and the SPH (design/run.h, sph_objective) objectives both add it, so they stay comparable.
  double prior_term(const Eigen::VectorXd& theta, Eigen::VectorXd* grad) const;
};

struct ConstraintSpec {
  TermSpec term;
  std::optional<double> lower, upper;
};

enum class FailurePolicy { kBacktrack, kPenalty, kAbort };
const char* to_string(FailurePolicy p);

// One backend option as written: its value and where it stands.
struct OptionValue {
  std::string key;
  std::variant<double, std::int64_t, bool, std::string> value;
  std::string where;  // "file:line:col"
  std::string path;   // "optimizer.options.key"
  std::string to_string() const;
};

struct OptimizerSpec {
  std::string backend = "nlopt";
  std::string algorithm;  // nlopt; empty for the others
  int max_evaluations = 0;
  double max_seconds = 0.0;
  FailurePolicy on_failure = FailurePolicy::kBacktrack;
  bool gradient_check = false;
  // What the optimiser's gradient is: the adjoint (exact for one rollout) or central differences
  // at difference_step (upper - lower) per parameter (the slope over a design step).
  enum class Gradient { kAdjoint, kDifferences } gradient = Gradient::kAdjoint;
  double difference_step = 0.01;
  // Frames; > 0 damps the adjoint by exp(-1 / adjoint_horizon) per frame a path spans (the
  // gradient of the design's recent effect on J, model::AdjointOptions::damping); 0 = the exact
  // adjoint. It applies to the optimiser's gradient and the landscape's gradient columns; the
  // gradient check at the start checks the exact adjoint and reports the damped one beside it.
  double adjoint_horizon = 0.0;
  std::vector<OptionValue> options;
  std::string where, algorithm_where;  // of [optimizer] and of its `algorithm` key
};

enum class SweepMethod { kLatinHypercube, kGrid, kList };
const char* to_string(SweepMethod m);

struct SweepSpec {
  SweepMethod method = SweepMethod::kLatinHypercube;
  int starts = 0;                             // lhs
  int points = 0;                             // grid, per parameter
  std::vector<Eigen::VectorXd> designs;       // list (theta)
  std::vector<std::string> labels;            // list: the training shape a design was named by, or ""
  int parallel = 2;
};

struct OutputSpec {
  std::filesystem::path dir;
  bool vtk = true, png = true, verify_sph = true;
  int png_frames = 4;
  int mesh_resolution = 96;
  std::vector<std::pair<std::string, TermSpec>> metrics;  // name, term (weight 1)
  // Per metric (same order): the direction that is better, if the file gives one (`sense`); the
  // report then says whether SPH finds the final design better on it.
  std::vector<std::optional<Sense>> metric_sense;
};

struct Problem {
  std::string file;  // as given (messages)
  std::string name;
  std::int64_t seed = 0;
  std::filesystem::path checkpoint;
  std::string checkpoint_where;
  SceneSpec scene;
  DesignSpec design;
  ObjectiveSpec objective;
  std::vector<ConstraintSpec> constraints;
  OptimizerSpec optimizer;
  std::optional<SweepSpec> sweep;
  OutputSpec output;
  std::string text;  // the whole file, kept for the results folder

  Eigen::VectorXd start() const;  // theta at the start (ParameterSpec::value)
};

// Parses and validates a problem document (everything but model and backend options, see above).
// Throws Error "<file>:<line>:<col>: <key>: <reason>".
Problem parse_problem(const toml::table& doc, const std::string& file, const std::string& text);
Problem parse_problem_text(const std::string& text, const std::string& source);
Problem parse_problem_file(const std::filesystem::path& path);

// Throws Error naming the problem file, the key and both values if the scene does not match the
// model: particle_radius, dt, the container (when the model uses wall features).
void check_against_model(const Problem& p, const model::ModelConfig& config);

// The SPH scene of the problem with `design_surface` (at the wanted parameters) added to the fixed
// surfaces, for ground-truth verification; duration = steps * dt.
struct SphSceneParts {
  sdf::Aabb container;
  std::vector<sdf::SdfPtr> surfaces;
};
SphSceneParts sph_scene_parts(const SceneSpec& scene, sdf::SdfPtr design_surface);
// Initial particles: those of the trajectory file, or of all blocks (sph::block_particles,
// ids = rows), and their velocities (m/s). `copy` selects an ensemble member (see [scene]
// ensemble): 0 is the state as written, copy k in 1..ensemble-1 adds the jitter drawn for
// (ensemble_seed, k); the velocities are not jittered. Error if copy is outside 0..ensemble-1.
void initial_state(const SceneSpec& scene, Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>& x,
                   Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>& v, int copy = 0);

// Parses "a r1 - 2 * r2 + r3 >= 0.02" (also "<="; a number may stand before a name with or
// without '*') over `names` into a . theta >= lower. Throws Error (plain message) if malformed or
// a name is unknown.
LinearConstraintSpec parse_linear_constraint(const std::string& text, const std::vector<std::string>& names);

}  // namespace surfsup::design
