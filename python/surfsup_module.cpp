// The Python module `surfsup` (pybind11): design problems for Python hosts such as FreeCAD,
// Blender or Salome (issue "Embedding in CAD workflows"). It wraps the C++ design layer the CLI
// uses (design/optimizers.h, design/rollout_evaluator.h, design/run.h), so an evaluation from
// Python gives the same bits as `surfsup design` records in history.h5.
//
// Contracts:
//   * surfsup::Error (bad input: the located message the CLI prints) -> surfsup.Error, a
//     subclass of ValueError; a failed evaluation -> surfsup.EvaluationError (RuntimeError).
//   * Vectors are NumPy float64 arrays of the problem's free parameters, physical units.
//   * The GIL is released while a rollout or an optimisation runs; the progress callback takes
//     it back for each call. An exception raised in the callback stops the run (outputs written)
//     and is re-raised from optimize().
//   * One Problem is used by one thread at a time (its evaluator holds workspaces).
#include <atomic>
#include <chrono>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>

#include <pybind11/eigen.h>
#include <pybind11/functional.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "core/error.h"
#include "core/version.h"
#include "design/optimizers.h"
#include "design/rollout_evaluator.h"
#include "design/run.h"
#include "io/mesh_io.h"
#include "model/checkpoint.h"
#include "sdf/marching_cubes.h"
#include "sdf/surface_toml.h"

namespace py = pybind11;
namespace fs = std::filesystem;
using namespace surfsup;

namespace {

// A rollout that failed (non-finite state, invalid shape): surfsup.EvaluationError.
struct EvaluationError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

struct PyModel {
  std::string path;
  model::Model<float> model;
};

class PyProblem {
 public:
  PyProblem(design::Problem problem, std::shared_ptr<const PyModel> m) : problem_(std::move(problem)), model_(std::move(m)) {
    if (!model_) {
      if (!fs::exists(problem_.checkpoint))
        fail("{}: model.checkpoint: {} does not exist (train a model first, see README)", problem_.checkpoint_where,
             problem_.checkpoint.string());
      model_ = std::make_shared<PyModel>(PyModel{problem_.checkpoint.string(), model::load_model(problem_.checkpoint)});
    }
    design::check_against_model(problem_, model_->model.config());
    evaluator_ = std::make_unique<design::RolloutEvaluator<float>>(problem_, model_->model);
    current_ = problem_.start();
  }

  const design::Problem& problem() const { return problem_; }
  int dim() const { return static_cast<int>(problem_.design.parameters.size()); }
  const Eigen::VectorXd& design() const { return current_; }
  double last_seconds() const { return last_seconds_; }

  void set_design(const Eigen::VectorXd& theta) {
    check_size(theta, "design");
    evaluator_->check_design(theta, "design");
    current_ = theta;
  }

  design::EvaluatorResult evaluate(const Eigen::VectorXd& theta, bool gradient) {
    check_size(theta, "evaluate");
    py::gil_scoped_release release;
    const auto t0 = std::chrono::steady_clock::now();
    design::EvaluatorResult r = evaluator_->evaluate(theta, gradient);
    last_seconds_ = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return r;
  }

  std::string surface_toml() const { return sdf::surface_to_toml(*evaluator_->surface_at(current_)); }

  void export_mesh(const std::string& path, int resolution) const {
    if (resolution < 8 || resolution > 1024) fail("export_mesh: resolution {} outside [8, 1024]", resolution);
    io::write_mesh(path, design::design_mesh(*evaluator_->surface_at(current_), problem_, resolution));
  }

  design::RunSummary optimize(const std::optional<std::string>& output_dir, const py::object& progress, bool resume,
                              std::optional<int> max_evaluations) {
    design::Problem problem = problem_;
    if (max_evaluations) {
      if (*max_evaluations < 0) fail("optimize: max_evaluations {} is negative", *max_evaluations);
      problem.optimizer.max_evaluations = *max_evaluations;
    }
    design::RunOptions o;
    o.verbose = false;
    o.resume = resume;
    if (output_dir) o.dir = *output_dir;
    o.start = current_;
    std::optional<py::error_already_set> callback_error;
    if (!progress.is_none()) {
      o.progress = [&](const design::EvaluationRecord& r) {
        py::gil_scoped_acquire acquire;
        try {
          const py::object keep = progress(r.index, r.J, r.theta);
          return keep.is_none() || keep.cast<bool>();
        } catch (py::error_already_set& e) {
          callback_error = std::move(e);
          return false;
        }
      };
    }
    design::RunSummary s;
    {
      py::gil_scoped_release release;
      s = design::run_design(problem, model_->model, o);
    }
    if (callback_error) throw std::move(*callback_error);
    current_ = s.theta_final;
    return s;
  }

 private:
  void check_size(const Eigen::VectorXd& theta, const char* what) const {
    if (theta.size() != dim())
      fail("{}: {} values given, the problem has {} free parameters", what, theta.size(), dim());
    if (!theta.allFinite()) fail("{}: the design has non-finite values", what);
  }

  design::Problem problem_;
  std::shared_ptr<const PyModel> model_;
  std::unique_ptr<design::RolloutEvaluator<float>> evaluator_;
  Eigen::VectorXd current_;
  double last_seconds_ = 0.0;
};

py::dict summary_dict(const design::RunSummary& s) {
  py::dict d;
  d["problem"] = s.problem;
  d["backend"] = s.backend;
  d["status"] = std::string(design::to_string(s.status));
  d["message"] = s.message;
  d["evaluations"] = s.evaluations;
  d["theta_initial"] = s.theta_initial;
  d["theta_final"] = s.theta_final;
  d["J_initial"] = s.J_initial;
  d["J_final"] = s.J_final;
  d["seconds"] = s.seconds;
  d["dir"] = s.dir.string();
  d["files"] = s.files;
  if (s.sph.done) {
    py::dict sph;
    sph["J_initial"] = s.sph.J_initial;
    sph["J_final"] = s.sph.J_final;
    sph["J_initial_stderr"] = s.sph.J_initial_stderr;  // NaN with one copy
    sph["J_final_stderr"] = s.sph.J_final_stderr;
    sph["status_initial"] = s.sph.status_initial;
    sph["status_final"] = s.sph.status_final;
    d["sph"] = sph;
  } else {
    d["sph"] = py::none();
  }
  return d;
}

py::dict history_dict(const fs::path& path) {
  const design::History h = design::read_history(path);
  const Eigen::Index n = static_cast<Eigen::Index>(h.records.size());
  const Eigen::Index dim = n ? h.records[0].theta.size() : 0;
  Eigen::MatrixXd theta(n, dim), grad(n, dim);
  Eigen::VectorXd J(n), seconds(n);
  grad.setConstant(std::numeric_limits<double>::quiet_NaN());
  py::list status, gradient;
  for (Eigen::Index i = 0; i < n; ++i) {
    const design::EvaluationRecord& r = h.records[static_cast<std::size_t>(i)];
    theta.row(i) = r.theta.transpose();
    if (r.grad_theta.size() == dim) grad.row(i) = r.grad_theta.transpose();
    J[i] = r.J;
    seconds[i] = r.seconds;
    status.append(std::string(design::to_string(r.status)));
    gradient.append(r.gradient);
  }
  py::dict d;
  d["theta"] = theta;
  d["J"] = J;
  d["grad"] = grad;
  d["gradient"] = gradient;
  d["status"] = status;
  d["seconds"] = seconds;
  d["backend"] = h.backend;
  d["problem_text"] = h.problem_text;
  return d;
}

}  // namespace

PYBIND11_MODULE(surfsup, m) {
  m.doc() =
      "surfsup: learned fluid simulation around SDF surfaces, and the design of those surfaces.\n\n"
      "Load a design problem (a TOML file or string, see problems/*.toml), evaluate its objective J\n"
      "and the adjoint gradient dJ/dtheta at a design, run its optimiser with a progress callback,\n"
      "read the history, and export the design as a mesh or as its surface TOML:\n\n"
      "    import surfsup\n"
      "    p = surfsup.Problem('problems/funnel.toml')     # the model its [model] checkpoint names\n"
      "    J, grad = p.evaluate(p.design)\n"
      "    result = p.optimize('results/funnel', progress=lambda k, J, theta: True)\n"
      "    p.export_mesh('funnel.stl')\n\n"
      "Bad input raises surfsup.Error with the message the command line prints.";
  m.attr("__version__") = kVersion;

  py::register_exception<Error>(m, "Error", PyExc_ValueError).doc() =
      "Bad input (a problem file, a value, a design): the message names file, key and reason.";
  py::register_exception<EvaluationError>(m, "EvaluationError", PyExc_RuntimeError).doc() =
      "A rollout failed (non-finite state, invalid shape); the message says how.";

  py::class_<PyModel, std::shared_ptr<PyModel>>(m, "Model", "A learned simulator loaded from a checkpoint (HDF5).")
      .def(py::init([](const std::string& path) {
             return std::make_shared<PyModel>(PyModel{path, model::load_model(path)});
           }),
           py::arg("path"), "Loads a checkpoint (results/models/*.h5); surfsup.Error names the file and what is wrong.")
      .def_property_readonly("path", [](const PyModel& pm) { return pm.path; })
      .def_property_readonly("kind", [](const PyModel& pm) { return std::string(model::to_string(pm.model.config().features.mode)); },
                             "'surfsup' (sees surfaces through their SDF) or 'gns_baseline' (surface particles).")
      .def_property_readonly("dt", [](const PyModel& pm) { return pm.model.config().dt; }, "Frame spacing, s.")
      .def("__repr__", [](const PyModel& pm) { return "<surfsup.Model " + pm.path + ">"; });

  py::class_<PyProblem>(m, "Problem", "A design problem bound to a learned model, with a current design (its start at first).")
      .def(py::init([](const std::string& path, std::shared_ptr<const PyModel> model) {
             return std::make_unique<PyProblem>(design::load_problem(path), std::move(model));
           }),
           py::arg("path"), py::arg("model") = py::none(),
           "Loads a problem file. model: a surfsup.Model, or None for the checkpoint the file names.")
      .def_static(
          "from_string",
          [](const std::string& text, const std::string& source, std::shared_ptr<const PyModel> model) {
            return std::make_unique<PyProblem>(design::load_problem_text(text, source), std::move(model));
          },
          py::arg("text"), py::arg("source") = "problem string", py::arg("model") = py::none(),
          "A problem from TOML text; `source` names it in error messages.")
      .def_property_readonly("name", [](const PyProblem& p) { return p.problem().name; })
      .def_property_readonly("dim", &PyProblem::dim, "Number of free parameters.")
      .def_property_readonly(
          "parameters",
          [](const PyProblem& p) {
            py::list out;
            for (const auto& ps : p.problem().design.parameters) {
              py::dict d;
              d["name"] = ps.name;
              d["start"] = ps.value;
              d["lower"] = ps.lower;
              d["upper"] = ps.upper;
              out.append(d);
            }
            return out;
          },
          "The free parameters: name, start, lower, upper (physical units).")
      .def_property("design", &PyProblem::design, &PyProblem::set_design,
                    "The current design (NumPy array). Setting it checks bounds, linear constraints and the shape.")
      .def(
          "evaluate",
          [](PyProblem& p, const std::optional<Eigen::VectorXd>& theta, bool gradient) {
            const design::EvaluatorResult r = p.evaluate(theta ? *theta : p.design(), gradient);
            if (r.status != design::EvalStatus::kOk)
              throw EvaluationError(fmt::format("evaluation failed ({}): {}", design::to_string(r.status), r.message));
            if (!gradient) return py::make_tuple(r.value, py::none());
            return py::make_tuple(r.value, Eigen::VectorXd(r.grad));
          },
          py::arg("theta") = py::none(), py::arg("gradient") = true,
          "J and dJ/dtheta (adjoint) at theta (default: the current design); (J, None) without the gradient.\n"
          "Raises surfsup.EvaluationError if the rollout fails. Releases the GIL while it runs.")
      .def_property_readonly("last_evaluation_seconds", &PyProblem::last_seconds,
                             "Wall seconds of the last evaluate() inside C++ (to measure the call overhead).")
      .def(
          "optimize",
          [](PyProblem& p, const std::optional<std::string>& output_dir, const py::object& progress, bool resume,
             std::optional<int> max_evaluations) {
            return summary_dict(p.optimize(output_dir, progress, resume, max_evaluations));
          },
          py::arg("output_dir") = py::none(), py::arg("progress") = py::none(), py::arg("resume") = false,
          py::arg("max_evaluations") = py::none(),
          "Runs the problem's optimiser from the current design and writes output_dir (default: the problem's\n"
          "[output] dir) as `surfsup design` does. progress(evaluation, J, theta) is called after every\n"
          "evaluation; returning False stops the run with every output written. max_evaluations overrides\n"
          "[optimizer] max_evaluations (as `surfsup design --max-evaluations`). resume continues the run\n"
          "recorded in output_dir/history.h5. Returns a summary dict\n"
          "(status, message, evaluations, theta_initial, theta_final, J_initial, J_final, sph, dir, files);\n"
          "the current design becomes theta_final.")
      .def("export_mesh", &PyProblem::export_mesh, py::arg("path"), py::arg("resolution") = 96,
           "Writes the current design's surface as a triangle mesh (.stl, .obj or .ply; marching cubes).")
      .def("surface_toml", &PyProblem::surface_toml, "The current design's surface as a surface TOML ([surface] tree).")
      .def("__repr__", [](const PyProblem& p) { return "<surfsup.Problem " + p.problem().name + ">"; });

  m.def("read_history", [](const std::string& path) { return history_dict(path); }, py::arg("path"),
        "Reads a run's history.h5: dict of theta (n x dim), J, grad (NaN rows where not computed), gradient,\n"
        "status, seconds, backend, problem_text.");
}
