// The C API (design/surfsup.h): handles wrap the C++ objects; every entry point catches every
// exception and turns it into a status and a thread-local message.
//
// Handles are checked before use against a registry of the live ones (a mutex-guarded set of
// addresses), so a null, freed or foreign handle is an INVALID_ARGUMENT status, not a crash; the
// registry compares addresses only and never reads through a handle it does not hold. A problem
// shares ownership of its model's network, so freeing the model first is safe.
#include "design/surfsup.h"

#include <cmath>
#include <exception>
#include <limits>
#include <memory>
#include <mutex>
#include <string>
#include <unordered_set>

#include <fmt/format.h>

#include "core/error.h"
#include "core/version.h"
#include "design/difference_gradient.h"
#include "design/optimizers.h"
#include "design/rollout_evaluator.h"
#include "design/run.h"
#include "io/mesh_io.h"
#include "model/checkpoint.h"
#include "sdf/marching_cubes.h"

struct surfsup_model {
  std::shared_ptr<const surfsup::model::Model<float>> model;
};

struct surfsup_problem {
  surfsup::design::Problem problem;
  std::shared_ptr<const surfsup::model::Model<float>> model;  // kept alive by the problem
  std::unique_ptr<surfsup::design::RolloutEvaluator<float>> evaluator;
  // What surfsup_problem_evaluate's gradient comes from: the adjoint (the evaluator) or, with
  // [optimizer] gradient = "differences", design-scale differences of it (as optimize uses).
  std::unique_ptr<surfsup::design::DifferenceGradient> differences;
  Eigen::VectorXd current;
};

namespace {

thread_local std::string g_error;

// The live handles (addresses only).
std::mutex g_handles_mutex;
std::unordered_set<const void*>& live_set(bool problems) {
  static std::unordered_set<const void*> models, probs;
  return problems ? probs : models;
}
bool is_live(const void* h, bool problem) {
  if (!h) return false;
  std::lock_guard<std::mutex> lock(g_handles_mutex);
  return live_set(problem).count(h) > 0;
}
void add_live(const void* h, bool problem) {
  std::lock_guard<std::mutex> lock(g_handles_mutex);
  live_set(problem).insert(h);
}
bool remove_live(const void* h, bool problem) {
  std::lock_guard<std::mutex> lock(g_handles_mutex);
  return live_set(problem).erase(h) > 0;
}

surfsup_status fail_with(surfsup_status s, std::string message) {
  g_error = std::move(message);
  return s;
}

// Runs f, mapping exceptions to statuses.
template <class F>
surfsup_status guarded(F&& f) {
  try {
    return f();
  } catch (const surfsup::Error& e) {
    return fail_with(SURFSUP_INPUT_ERROR, e.what());
  } catch (const std::exception& e) {
    return fail_with(SURFSUP_INTERNAL_ERROR, e.what());
  } catch (...) {
    return fail_with(SURFSUP_INTERNAL_ERROR, "unknown exception");
  }
}

surfsup_status finish_load(surfsup::design::Problem p, const surfsup_model* model, surfsup_problem** out) {
  auto h = std::make_unique<surfsup_problem>();
  h->problem = std::move(p);
  h->model = model->model;
  h->evaluator = std::make_unique<surfsup::design::RolloutEvaluator<float>>(h->problem, *h->model);
  h->differences = surfsup::design::differences_for(h->problem.optimizer, *h->evaluator, h->evaluator->space());
  h->current = h->problem.start();
  *out = h.release();
  add_live(*out, true);
  return SURFSUP_OK;
}

surfsup_status not_live(const char* fn, const char* what) {
  return fail_with(SURFSUP_INVALID_ARGUMENT,
                   fmt::format("{}: {} is not a live handle (null, already freed, or not made by surfsup)", fn, what));
}

}  // namespace

extern "C" {

const char* surfsup_last_error(void) { return g_error.c_str(); }

const char* surfsup_version(void) {
  static const std::string v = std::string("surfsup ") + surfsup::kVersion;
  return v.c_str();
}

surfsup_status surfsup_model_load(const char* path, surfsup_model** out) {
  if (!path || !out) return fail_with(SURFSUP_INVALID_ARGUMENT, "surfsup_model_load: null argument");
  *out = nullptr;
  return guarded([&] {
    auto m = std::make_unique<surfsup_model>();
    m->model = std::make_shared<const surfsup::model::Model<float>>(surfsup::model::load_model(path));
    *out = m.release();
    add_live(*out, false);
    return SURFSUP_OK;
  });
}

void surfsup_model_free(surfsup_model* model) {
  if (remove_live(model, false)) delete model;  // null, freed or foreign: nothing happens
}

surfsup_status surfsup_problem_load_file(const char* path, const surfsup_model* model, surfsup_problem** out) {
  if (!path || !out) return fail_with(SURFSUP_INVALID_ARGUMENT, "surfsup_problem_load_file: null argument");
  *out = nullptr;
  if (!is_live(model, false)) return not_live("surfsup_problem_load_file", "model");
  return guarded([&] { return finish_load(surfsup::design::load_problem(path), model, out); });
}

surfsup_status surfsup_problem_load_string(const char* text, const char* source, const surfsup_model* model,
                                           surfsup_problem** out) {
  if (!text || !out) return fail_with(SURFSUP_INVALID_ARGUMENT, "surfsup_problem_load_string: null argument");
  *out = nullptr;
  if (!is_live(model, false)) return not_live("surfsup_problem_load_string", "model");
  return guarded([&] {
    return finish_load(surfsup::design::load_problem_text(text, source ? source : "problem string"), model, out);
  });
}

void surfsup_problem_free(surfsup_problem* problem) {
  if (remove_live(problem, true)) delete problem;  // null, freed or foreign: nothing happens
}

int surfsup_problem_dim(const surfsup_problem* problem) {
  return is_live(problem, true) ? static_cast<int>(problem->problem.design.parameters.size()) : -1;
}

surfsup_status surfsup_problem_parameter(const surfsup_problem* problem, int i, const char** name, double* start,
                                         double* lower, double* upper) {
  if (!is_live(problem, true)) return not_live("surfsup_problem_parameter", "problem");
  if (i < 0 || i >= surfsup_problem_dim(problem))
    return fail_with(SURFSUP_INVALID_ARGUMENT, fmt::format("surfsup_problem_parameter: index {} outside [0, {})", i,
                                                           surfsup_problem_dim(problem)));
  const auto& ps = problem->problem.design.parameters[static_cast<std::size_t>(i)];
  if (name) *name = ps.name.c_str();
  if (start) *start = ps.value;
  if (lower) *lower = ps.lower;
  if (upper) *upper = ps.upper;
  return SURFSUP_OK;
}

surfsup_status surfsup_problem_evaluate(surfsup_problem* problem, const double* theta, double* J, double* grad) {
  if (!is_live(problem, true)) return not_live("surfsup_problem_evaluate", "problem");
  if (!theta || !J) return fail_with(SURFSUP_INVALID_ARGUMENT, "surfsup_problem_evaluate: null theta or J");
  *J = std::numeric_limits<double>::quiet_NaN();
  return guarded([&] {
    const int n = surfsup_problem_dim(problem);
    const Eigen::VectorXd t = Eigen::Map<const Eigen::VectorXd>(theta, n);
    surfsup::design::Evaluator& ev = problem->differences
                                         ? static_cast<surfsup::design::Evaluator&>(*problem->differences)
                                         : *problem->evaluator;
    const surfsup::design::EvaluatorResult r = ev.evaluate(t, grad != nullptr);
    if (r.status != surfsup::design::EvalStatus::kOk)
      return fail_with(SURFSUP_EVALUATION_FAILED,
                       fmt::format("evaluation failed ({}): {}", surfsup::design::to_string(r.status), r.message));
    *J = r.value;
    if (grad) Eigen::Map<Eigen::VectorXd>(grad, n) = r.grad;
    return SURFSUP_OK;
  });
}

surfsup_status surfsup_problem_optimize(surfsup_problem* problem, const char* output_dir, surfsup_progress_fn progress,
                                        void* user_data, double* theta_final, double* J_final) {
  if (!is_live(problem, true)) return not_live("surfsup_problem_optimize", "problem");
  return guarded([&] {
    surfsup::design::RunOptions o;
    o.verbose = false;
    if (output_dir) o.dir = output_dir;
    o.start = problem->current;
    if (progress)
      o.progress = [&](const surfsup::design::EvaluationRecord& r) {
        return progress(r.index, r.J, r.theta.data(), static_cast<int>(r.theta.size()), user_data) == 0;
      };
    const surfsup::design::RunSummary s = surfsup::design::run_design(problem->problem, *problem->model, o);
    problem->current = s.theta_final;
    if (theta_final) Eigen::Map<Eigen::VectorXd>(theta_final, s.theta_final.size()) = s.theta_final;
    if (J_final) *J_final = s.J_final;
    switch (s.status) {
      case surfsup::design::OptimizeStatus::kConverged: return SURFSUP_OK;
      case surfsup::design::OptimizeStatus::kStopped:
        // Running out of the problem's own evaluation budget is a normal end.
        if (s.message.find("max_evaluations") != std::string::npos || s.message.find("max_seconds") != std::string::npos)
          return SURFSUP_OK;
        return fail_with(SURFSUP_STOPPED, "stopped: " + s.message);
      default:
        return fail_with(SURFSUP_EVALUATION_FAILED,
                         fmt::format("{}: {}", surfsup::design::to_string(s.status), s.message));
    }
  });
}

surfsup_status surfsup_problem_current_design(const surfsup_problem* problem, double* theta) {
  if (!is_live(problem, true)) return not_live("surfsup_problem_current_design", "problem");
  if (!theta) return fail_with(SURFSUP_INVALID_ARGUMENT, "surfsup_problem_current_design: null theta");
  Eigen::Map<Eigen::VectorXd>(theta, problem->current.size()) = problem->current;
  return SURFSUP_OK;
}

surfsup_status surfsup_problem_set_design(surfsup_problem* problem, const double* theta) {
  if (!is_live(problem, true)) return not_live("surfsup_problem_set_design", "problem");
  if (!theta) return fail_with(SURFSUP_INVALID_ARGUMENT, "surfsup_problem_set_design: null theta");
  return guarded([&] {
    const Eigen::VectorXd t = Eigen::Map<const Eigen::VectorXd>(theta, surfsup_problem_dim(problem));
    problem->evaluator->check_design(t, "surfsup_problem_set_design");
    problem->current = t;
    return SURFSUP_OK;
  });
}

surfsup_status surfsup_problem_export_mesh(const surfsup_problem* problem, const char* path, int resolution) {
  if (!is_live(problem, true)) return not_live("surfsup_problem_export_mesh", "problem");
  if (!path) return fail_with(SURFSUP_INVALID_ARGUMENT, "surfsup_problem_export_mesh: null path");
  if (resolution < 8 || resolution > 1024)
    return fail_with(SURFSUP_INVALID_ARGUMENT, fmt::format("surfsup_problem_export_mesh: resolution {} outside [8, 1024]", resolution));
  return guarded([&] {
    const surfsup::sdf::SdfPtr s = problem->evaluator->surface_at(problem->current);
    surfsup::io::write_mesh(path, surfsup::design::design_mesh(*s, problem->problem, resolution));
    return SURFSUP_OK;
  });
}

}  // extern "C"
