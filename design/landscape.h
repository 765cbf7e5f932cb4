#pragma once
// Landscapes: a design problem's objective, its [[output.metrics]] and the adjoint gradient on a
// grid of one or two of its free parameters (the others at their start values), under the
// learned model and, optionally, under the SPH ground truth (DESIGN.md, design/). Where the two
// agree, the model's designs and gradients can be trusted; the rank correlation says how far.
//
// Grid spec (CLI --grid): "r1=0.08:0.28:11,r2=0.02:0.12:6", per axis a free parameter's name,
// the first and last value and the number of points (evenly spaced; 1 point needs first = last).
// Axes must lie within the parameter's [lower, upper]; at most two; a parameter once.
//
// Section spec (CLI --grid with --through DESIGN): for design spaces too large for parameter axes
// (a DeepSDF code of 32 entries), "t=FIRST:LAST:POINTS[,s=FIRST:LAST:POINTS]" on the plane
//   theta = start + t (through - start) + s e,
// e a unit random direction orthogonal to (through - start), scaled to its length (drawn from the
// problem's seed, so a section is reproducible): t = 0 is the start, t = 1 the through design
// (e.g. a run's final one). Points outside the bounds or the constraints are infeasible (recorded,
// not evaluated); the gradient columns are directional derivatives dJ/dt, dJ/ds.
//
// Per grid point: feasibility (bounds, linear constraints, a valid shape; infeasible points are
// recorded, not evaluated), then under the model J, dJ/dtheta of the axes' parameters (adjoint)
// and the metrics (means over the scene's ensemble, design/problem.h); optionally central
// differences of the model's J at +-fd_step * (upper - lower) per axis (is the adjoint's sign
// the one a design-scale step sees?); with `sph`, J and the metrics on the SPH trajectories
// (design::sph_objective), with J's standard error over an ensemble's copies.
//
// Outputs in `dir`:
//   landscape.h5, landscape.csv  every point (theta, statuses, values, gradients), rewritten
//                                atomically after each point (the resume record)
//   landscape.png                J: the model's map with gradient arrows (the direction the
//                                optimiser moves: +grad to maximise, -grad to minimise) beside
//                                SPH's, the model's best outlined red and SPH's best orange
//                                (for one axis: a line plot with tangents)
//   metric_<name>.png            the same for each metric (no arrows)
//   landscape.md, summary.json   rank correlations model vs SPH (J and each metric), SPH's value
//                                at the model's best point against the SPH grid's best (and its
//                                rank; with an ensemble also the resolved rank, counting only
//                                the points better by more than twice the standard error of the
//                                difference), the gradient-sign agreement, the table of points
// Resume: the points recorded in landscape.h5 for the same problem text and grid are not
// recomputed (a model-only record is completed with SPH when `sph` is asked later).
// Work: `workers` threads take points from a queue, each with its own evaluator and one OpenMP
// thread; the results do not depend on the number of workers. Interrupts (the flag) are
// checked between points: the points under way finish and every output is written.
// MPI (core/cluster.h): the points to compute are divided over the ranks (k mod ranks); rank r
// records its own in landscape.rank<r>.h5 after each point; at the end the points are gathered,
// rank 0 writes landscape.h5 and every other output (the same as one process's) and removes the
// rank records. --resume reads landscape.h5 and any rank records, so a stopped MPI job resumes on
// any number of ranks. Every rank must see the same output folder (a shared filesystem). Other
// ranks return the merged points without the statistics.
#include <atomic>
#include <filesystem>
#include <functional>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "design/problem.h"
#include "model/model.h"

namespace surfsup::design {

struct GridAxis {
  std::string name;
  int parameter = 0;          // index among the free parameters; -1 for a section axis
  Eigen::VectorXd direction;  // a section axis: the step in theta per unit of the axis (every free parameter)
  double first = 0, last = 0;
  int points = 1;
  double value(int i) const { return points == 1 ? first : first + (last - first) * i / (points - 1.0); }
  bool section() const { return parameter < 0; }
};

// Error "--grid '<spec>': <what>" naming the axis at fault: malformed, unknown parameter (the
// free ones are listed), outside the parameter's bounds, points < 1, a parameter twice, > 2 axes.
std::vector<GridAxis> parse_grid_spec(const std::string& spec, const Problem& problem);

// Error "--grid '<spec>': <what>": malformed, an axis other than t then s, points < 1, or a
// `through` design equal to the start or of another length than the free parameters.
std::vector<GridAxis> parse_section_spec(const std::string& spec, const Problem& problem, const Eigen::VectorXd& through);

// The final design of a design run's summary.json (`surfsup design`: final.theta), checked against
// the problem's free parameters by name. Error naming the file if it is not such a summary.
Eigen::VectorXd read_run_design(const std::filesystem::path& summary_json, const Problem& problem);

struct LandscapePoint {
  std::vector<int> index;  // per axis
  Eigen::VectorXd theta;   // every free parameter
  bool feasible = true;
  bool model_done = false, sph_done = false;
  std::string model_status, sph_status;  // EvalStatus names / SphEvaluation::status
  double model_J = 0, sph_J = 0;         // NaN where not computed or failed
  double sph_J_stderr = std::numeric_limits<double>::quiet_NaN();  // SphEvaluation::J_stderr (NaN: one copy)
  Eigen::VectorXd model_grad, model_fd;  // per axis (NaN where not computed)
  std::vector<double> model_metrics, sph_metrics;
  double model_seconds = 0, sph_seconds = 0;
};

struct LandscapeOptions {
  std::filesystem::path dir;  // required
  bool sph = false;
  bool resume = false;
  int workers = 2;
  double fd_step = 0.0;  // > 0: central differences at fd_step * (upper - lower) (a section axis:
                         // fd_step * (last - first) of the axis); 0: none
  const std::atomic<bool>* interrupt = nullptr;
  bool verbose = true;
  // Called (under a lock, from a worker) after each point is recorded; false stops the run as an
  // interrupt does. May be empty.
  std::function<bool(const LandscapePoint&)> progress;
};

struct LandscapeSummary {
  std::vector<GridAxis> axes;
  std::vector<std::string> metric_names;
  std::vector<LandscapePoint> points;  // row-major over the axes (the last axis fastest)
  bool complete = false;               // every feasible point done (model, and SPH if asked)
  int evaluated = 0, resumed = 0;      // points computed in this call / taken from the record
  // Model vs SPH over the points where both are finite (NaN without SPH or with < 3 points).
  double rank_correlation = 0;
  std::vector<double> metric_rank_correlations;
  int model_best = -1, sph_best = -1;  // point indices (the problem's sense), -1 if none
  double sph_at_model_best = 0;        // NaN if unknown
  int sph_rank_of_model_best = 0;      // 1 = SPH's best; 0 if unknown
  // The same rank counting only the points better by more than twice the standard error of the
  // difference, sqrt(se_a^2 + se_b^2) (sph_J_stderr; an ensemble's SPH values): 0 if unknown.
  int sph_resolved_rank_of_model_best = 0;
  int sph_ranked = 0;                  // points with an SPH value
  // Section grids: the point at t = 1, s = 0 (the through design) if the grid holds it, else -1,
  // and its rank among the SPH values (1 = best; 0 if unknown).
  int through_point = -1;
  int sph_rank_of_through = 0;
  int sph_resolved_rank_of_through = 0;
  // With fd_step: the share of (point, axis) pairs with |fd| > 0 where sign(adjoint) = sign(fd).
  double gradient_sign_agreement = 0;
  int gradient_sign_pairs = 0;
  std::vector<std::string> files;
};

LandscapeSummary run_landscape(const Problem& problem, const model::Model<float>& model,
                               const std::vector<GridAxis>& axes, const LandscapeOptions& options);

}  // namespace surfsup::design
