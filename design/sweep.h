#pragma once
// Sweeps over initial designs ([sweep] in a problem file): several starts of the same problem,
// run concurrently, and a robustness summary (DESIGN.md, design/).
//
// Starts (theta, the free parameters):
//   lhs    `starts` points of a Latin hypercube over the bounds (one point per stratum and axis,
//          uniform inside the stratum), seeded by the problem's seed;
//   grid   `points` per parameter, evenly spaced from lower to upper (cartesian product);
//   list   the given designs.
// A start that violates a linear constraint or is not a valid shape is replaced, for lhs, by a
// fresh draw of its strata (up to 1000 tries) and dropped, for grid, with a note; a listed design
// that violates one is an Error naming it.
//
// Each start k runs run_design (design/run.h) into <dir>/start_<k>/ with the light outputs
// (history, summary, final design); `parallel` starts run at once, each with one OpenMP thread.
// Then <dir>/ receives
//   sweep.md, sweep.csv   one row per start: initial theta, final theta, J initial and final,
//                         evaluations, status
//   robustness.png        final (and initial) objective per start
//   parameters.png        final parameters per start, as fractions of their bounds
//   final_design.toml/.stl the best start's final design
//   summary.json          the table as JSON, the best start, and (verify_sph) the SPH objective of
//                         the best start's initial and final designs.
// --resume resumes every start that has a history.
// Under MPI (core/cluster.h) start k runs on rank k mod ranks, its files written by that rank;
// the ranks' RunSummaries are gathered (the fields the table uses), and rank 0 alone writes the
// files above (and runs the SPH check), so the outputs equal one process's. Every rank returns the
// gathered summary; `sph` is filled on rank 0 only. The output folder must be one filesystem that
// every rank sees (as a cluster's home or scratch space is).
#include <filesystem>
#include <vector>

#include <Eigen/Core>

#include "design/run.h"

namespace surfsup::design {

struct SweepStart {
  int index = 0;
  Eigen::VectorXd theta0;
  RunSummary run;
};

struct SweepSummary {
  std::vector<SweepStart> starts;
  int best_start = -1;
  double best_J = 0.0;
  std::vector<std::string> notes;  // dropped grid points
  SphCheck sph;                    // of the best start
  std::filesystem::path dir;
};

// The initial designs of problem.sweep (Error if there is none). `notes` receives dropped points.
std::vector<Eigen::VectorXd> sweep_starts(const Problem& problem, std::vector<std::string>* notes = nullptr);

SweepSummary run_sweep(const Problem& problem, const model::Model<float>& model, const RunOptions& options = {});

}  // namespace surfsup::design
