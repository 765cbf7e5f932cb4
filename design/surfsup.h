/* surfsup C API: design problems for programs in C or any language with a C FFI.
 *
 * Opaque handles, status codes, no exceptions across the boundary: every function returns a
 * surfsup_status (SURFSUP_OK = 0) and, on failure, leaves a message for surfsup_last_error()
 * (per thread, valid until the next failing call on that thread). Nothing here prints.
 *
 * Handles are checked against the live ones before use: a null, freed or foreign handle gives
 * SURFSUP_INVALID_ARGUMENT (never a crash), and the free functions ignore such handles (a double
 * free does nothing). A problem keeps its model's network alive: the model handle may be freed
 * first. (A freed handle's address can be reused by a later handle of the same kind, which it
 * then names; freeing a handle while another thread uses it is not supported.) A progress
 * callback that throws (a C++ host) ends optimize like a failed run: SURFSUP_EVALUATION_FAILED,
 * the message "failed: exception in a callback: <what>", and every output written.
 *
 *   surfsup_model*   a learned simulator loaded from a checkpoint (read-only; one model may serve
 *                    several problems, also on several threads)
 *   surfsup_problem* a design problem (file or TOML text, design/problem.h) bound to a model, with
 *                    a current design theta (its free parameters, physical units), initially the
 *                    problem's start. One problem handle is used by one thread at a time.
 *
 * Typical use:
 *   surfsup_model* m;  surfsup_model_load("model.h5", &m);
 *   surfsup_problem* p;  surfsup_problem_load_file("problems/funnel.toml", m, &p);
 *   double J, grad[2], theta[2];
 *   surfsup_problem_current_design(p, theta);
 *   surfsup_problem_evaluate(p, theta, &J, grad);
 *   surfsup_problem_optimize(p, NULL, progress, NULL, theta, &J);   (writes results/<name>/)
 *   surfsup_problem_export_mesh(p, "final.stl", 96);
 *   surfsup_problem_free(p);  surfsup_model_free(m);
 */
#ifndef SURFSUP_DESIGN_SURFSUP_H
#define SURFSUP_DESIGN_SURFSUP_H

#ifdef __cplusplus
extern "C" {
#endif

typedef enum surfsup_status {
  SURFSUP_OK = 0,
  SURFSUP_INVALID_ARGUMENT = 1,   /* a null, freed or foreign handle, a null pointer, an index out of range */
  SURFSUP_INPUT_ERROR = 2,        /* a bad file or value: the message names file, key and reason */
  SURFSUP_EVALUATION_FAILED = 3,  /* the rollout failed (non-finite, invalid shape); see the message */
  SURFSUP_STOPPED = 4,            /* optimize: stopped by the callback or a limit; results written */
  SURFSUP_INTERNAL_ERROR = 5      /* anything else (a bug): the message says what */
} surfsup_status;

typedef struct surfsup_model surfsup_model;
typedef struct surfsup_problem surfsup_problem;

/* The message of the last failing call on this thread ("" if none). */
const char* surfsup_last_error(void);
/* "surfsup <version>". */
const char* surfsup_version(void);

surfsup_status surfsup_model_load(const char* checkpoint_path, surfsup_model** out);
void surfsup_model_free(surfsup_model* model);

/* Loads and validates a problem (every check of `surfsup design`, including the model match).
 * `model` must outlive the problem. `source_name` names the text in messages (may be NULL). */
surfsup_status surfsup_problem_load_file(const char* path, const surfsup_model* model, surfsup_problem** out);
surfsup_status surfsup_problem_load_string(const char* toml_text, const char* source_name, const surfsup_model* model,
                                           surfsup_problem** out);
void surfsup_problem_free(surfsup_problem* problem);

/* Number of free parameters (or -1 for a handle that is not live). */
int surfsup_problem_dim(const surfsup_problem* problem);
/* Parameter i: name (owned by the problem), start value, bounds. Any output may be NULL. */
surfsup_status surfsup_problem_parameter(const surfsup_problem* problem, int i, const char** name, double* start,
                                         double* lower, double* upper);

/* J(theta) in the problem's own sense (maximised or minimised) and, if grad is not NULL, dJ/dtheta
 * (dim values) by the adjoint rollout, or by central differences where the problem says
 * [optimizer] gradient = "differences" (the gradient optimize uses). theta: dim values. A failed rollout is
 * SURFSUP_EVALUATION_FAILED (J is then NaN). */
surfsup_status surfsup_problem_evaluate(surfsup_problem* problem, const double* theta, double* J, double* grad);

/* Progress callback of optimize: called after every evaluation with its index, J (NaN if it
 * failed) and theta (dim values). Return 0 to continue, nonzero to stop (the run then ends with
 * SURFSUP_STOPPED, every output written). */
typedef int (*surfsup_progress_fn)(int evaluation, double J, const double* theta, int dim, void* user_data);

/* Runs the problem's optimiser from the current design (design/run.h): writes output_dir (NULL:
 * the problem's [output] dir) and sets the current design to the best one found. theta_final
 * (dim values) and J_final may be NULL. Returns SURFSUP_OK when the backend converged or ran out
 * of evaluations normally, SURFSUP_STOPPED when stopped, SURFSUP_EVALUATION_FAILED when the run
 * was aborted or the backend failed (message). */
surfsup_status surfsup_problem_optimize(surfsup_problem* problem, const char* output_dir, surfsup_progress_fn progress,
                                        void* user_data, double* theta_final, double* J_final);

/* The current design (dim values), and setting it (bounds, linear and shape constraints checked). */
surfsup_status surfsup_problem_current_design(const surfsup_problem* problem, double* theta);
surfsup_status surfsup_problem_set_design(surfsup_problem* problem, const double* theta);

/* The current design surface as a closed triangle mesh (marching cubes, `resolution` cells along
 * the longest side of its box): STL, OBJ, PLY or VTP by the extension of `path`. */
surfsup_status surfsup_problem_export_mesh(const surfsup_problem* problem, const char* path, int resolution);

#ifdef __cplusplus
}
#endif

#endif /* SURFSUP_DESIGN_SURFSUP_H */
