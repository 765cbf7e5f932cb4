#pragma once
// A design run: a problem, a model, a backend -> results/<problem>/ (DESIGN.md, design/).
//
// run_design(problem, model, options):
//   1. builds the RolloutEvaluator, the Objective (limits, failure policy, interrupt flag) and the
//      backend; with --resume, replays <dir>/history.h5 (design/objective.h: the run retraces the
//      recorded evaluations without simulating, then continues); the stored problem text and
//      backend must equal the run's, else Error;
//   2. optional gradient check at the start, in double (the model cast): adjoint dJ/dtheta against
//      central differences (h_i = 1e-6 (upper_i - lower_i)), with the float adjoint beside it,
//      printed and written to gradient_check.json;
//   3. optimises, logging every evaluation on stderr and rewriting history.h5 / history.csv after
//      each (atomically), so an interrupted run (Ctrl-C, a limit) keeps every evaluation so far;
//   4. writes the outputs for the initial and the best design (the best successful evaluation
//      within feasibility 1e-4, see Objective::best; the start if none is better):
//        problem.toml                    the problem as given
//        summary.json                    status, counts, initial/final theta and J, SPH check, files
//        history.h5, history.csv         every evaluation (x, theta, J, f, gradients, constraints,
//                                        status, message, seconds)
//        gradient_check.json             when asked
//        initial_design.toml, final_design.toml, initial_design.stl, final_design.stl
//        convergence.png                 J per evaluation and best so far
//        vtk/{initial,final}/rollout.pvd ParaView: particles per frame + the surface mesh
//        png/{initial,final}_<frame>.png the surface and the fluid at png_frames frames
//        report.md                       ties them together
//   5. verification (output.verify_sph): the initial and the final design re-simulated with the
//      ground-truth DFSPH (sph::Solver, the scene's [scene.sph] settings, same steps and frame dt),
//      and the objective evaluated on those trajectories; both go into summary.json and report.md,
//      with the [[output.metrics]] of both designs under the model and under SPH.
// Interrupts are checked between evaluations: the evaluation under way finishes, then the run
// stops with status "stopped" and writes every output.
//
// Threads: the rollout uses OpenMP inside; sweeps (design/sweep.h) run starts concurrently with
// one thread each. HDF5 files are written under one process-wide lock (serial libhdf5).
#include <atomic>
#include <filesystem>
#include <functional>
#include <limits>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "design/objective.h"
#include "design/optimizer.h"
#include "design/problem.h"
#include "io/mesh.h"
#include "model/model.h"

namespace surfsup::design {

struct RunOptions {
  bool resume = false;
  const std::atomic<bool>* interrupt = nullptr;
  std::optional<std::filesystem::path> dir;  // default: problem.output.dir
  std::optional<Eigen::VectorXd> start;     // theta; default: the problem's start
  bool verbose = true;                      // one stderr line per evaluation
  std::string log_prefix = "design";
  bool full_outputs = true;  // false: history, summary and final design only (sweep starts)
  // Called after every evaluation; returning false stops the run (the C API's progress callback).
  std::function<bool(const EvaluationRecord&)> progress;
};

struct SphCheck {
  bool done = false;
  double J_initial = 0.0, J_final = 0.0;
  // SphEvaluation::J_stderr of each (NaN with one copy).
  double J_initial_stderr = std::numeric_limits<double>::quiet_NaN(), J_final_stderr = std::numeric_limits<double>::quiet_NaN();
  std::vector<std::pair<std::string, std::pair<double, double>>> metrics;  // name, (initial, final)
  std::string status_initial, status_final;
  double seconds = 0.0;
};

struct RunSummary {
  std::string problem, backend;
  OptimizeStatus status = OptimizeStatus::kFailed;
  std::string message;
  int evaluations = 0, replayed = 0, failed_evaluations = 0;
  Eigen::VectorXd theta_initial, theta_final;
  double J_initial = 0.0, J_final = 0.0;  // model rollouts (NaN if the evaluation failed)
  int best_index = -1;
  SphCheck sph;
  std::optional<double> gradient_check_max_rel_error;
  // The check found adjoint and central differences both below the differences' rounding: J does
  // not depend on the parameters at the start (the optimiser has no direction).
  bool gradient_check_flat = false;
  // [[output.metrics]] on the model's rollouts of the initial and final designs (full outputs).
  std::vector<std::pair<std::string, std::pair<double, double>>> model_metrics;
  double seconds = 0.0;
  std::filesystem::path dir;
  std::vector<std::string> files;  // written, relative to dir
};

RunSummary run_design(const Problem& problem, const model::Model<float>& model, const RunOptions& options = {});

// The marching-cubes mesh of a design surface at `resolution` cells along the longest side of its
// bounds (the scene's container where the surface is unbounded), padded by 3 cells: what every
// exported design STL is (the run, sweeps, the C API, the Python module).
io::TriangleMesh design_mesh(const sdf::Sdf& surface, const Problem& problem, int resolution);

// ---- history files ------------------------------------------------------------------------
inline constexpr const char* kHistorySchema = "surfsup.design_history";
inline constexpr int kHistoryVersion = 1;
// Writes history.h5 (with the problem text and backend as attributes) and history.csv.
void write_history(const std::filesystem::path& dir, const std::vector<EvaluationRecord>& history,
                   const std::vector<std::string>& names, const std::string& problem_text,
                   const std::string& backend);
struct History {
  std::vector<EvaluationRecord> records;
  std::string problem_text, backend;
};
// Error naming the file if it is missing or malformed.
History read_history(const std::filesystem::path& h5);

// SPH verification of one design: the objective and the [[output.metrics]] on the ground-truth
// trajectories, each the mean over the scene's ensemble copies (design/problem.h); `frames` are
// copy 0's. A copy that fails (a solver status, or a start the solver refuses) makes J and every
// metric NaN, with the reason in `status` ("ok" otherwise). J_stderr is the standard error of that
// mean, s / sqrt(K) with s the sample standard deviation of the K copies' J: how far another draw
// of K jitters could move J (NaN with K = 1 or a failed copy). The prior term is a constant in it.
struct SphEvaluation {
  double J = 0.0;
  double J_stderr = std::numeric_limits<double>::quiet_NaN();
  std::vector<double> metrics;
  std::string status;
  std::vector<Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>> frames;
};
// The design surface is the problem's at theta (the design parameters); J includes the prior term.
SphEvaluation sph_objective(const Problem& problem, const Eigen::VectorXd& theta);

// The report's verdict on a metric under SPH: "**yes**" if the final value is better than the
// initial one in the metric's sense, "no" if not, "-" without a sense or with a non-finite value.
std::string metric_verdict(const std::optional<Sense>& sense, double initial, double final);
// A value for the reports: "{:.6g}", followed by " +- {:.2g}" where `se` (a standard error, e.g.
// SphEvaluation::J_stderr) is finite.
std::string with_stderr(double value, double se);
// The report's "better" column for a metric: "higher", "lower" or "-" (no sense given).
const char* better_direction(const std::optional<Sense>& sense);

// The process-wide lock around libhdf5 calls of design runs.
std::mutex& hdf5_mutex();

}  // namespace surfsup::design
