/* A C program using surfsup's design layer through its C API (design/surfsup.h):
 *   design_example <model.h5> <problem.toml> <output dir> [max evaluations]
 * loads the model and the problem, prints the free parameters, evaluates the objective and its
 * adjoint gradient at the start, runs the optimiser with a progress callback that stops it after
 * `max evaluations` (default 2), and exports the final design as an STL mesh. Exit status 0 on
 * success, 1 with the library's message on any failure. */
#include <stdio.h>
#include <stdlib.h>

#include "design/surfsup.h"

struct progress_state {
  int max_evaluations;
  int seen;
};

static int on_progress(int evaluation, double J, const double* theta, int dim, void* user) {
  struct progress_state* s = (struct progress_state*)user;
  printf("  evaluation %d: J = %.6g at (", evaluation, J);
  for (int i = 0; i < dim; ++i) printf("%s%.5g", i ? ", " : "", theta[i]);
  printf(")\n");
  s->seen = evaluation + 1;
  return s->seen >= s->max_evaluations; /* nonzero: stop */
}

static int check(surfsup_status s, const char* what) {
  if (s == SURFSUP_OK) return 0;
  fprintf(stderr, "error: %s: status %d: %s\n", what, (int)s, surfsup_last_error());
  return 1;
}

int main(int argc, char** argv) {
  if (argc < 4) {
    fprintf(stderr, "usage: %s <model.h5> <problem.toml> <output dir> [max evaluations]\n", argv[0]);
    return 2;
  }
  struct progress_state state = {argc > 4 ? atoi(argv[4]) : 2, 0};
  surfsup_model* model = NULL;
  surfsup_problem* problem = NULL;
  int rc = 1;
  printf("%s\n", surfsup_version());
  if (check(surfsup_model_load(argv[1], &model), "loading the model")) goto done;
  if (check(surfsup_problem_load_file(argv[2], model, &problem), "loading the problem")) goto done;

  const int dim = surfsup_problem_dim(problem);
  double theta[16], grad[16], J = 0.0;
  if (dim < 1 || dim > 16) {
    fprintf(stderr, "error: this example handles 1..16 parameters, the problem has %d\n", dim);
    goto done;
  }
  for (int i = 0; i < dim; ++i) {
    const char* name;
    double start, lower, upper;
    if (check(surfsup_problem_parameter(problem, i, &name, &start, &lower, &upper), "reading a parameter")) goto done;
    printf("parameter %s = %g in [%g, %g]\n", name, start, lower, upper);
  }
  if (check(surfsup_problem_current_design(problem, theta), "reading the design")) goto done;
  if (check(surfsup_problem_evaluate(problem, theta, &J, grad), "evaluating")) goto done;
  printf("J at the start = %.6g, gradient (", J);
  for (int i = 0; i < dim; ++i) printf("%s%.4g", i ? ", " : "", grad[i]);
  printf(")\n");

  /* A bad call reports, it does not crash. */
  if (surfsup_problem_parameter(problem, dim, NULL, NULL, NULL, NULL) != SURFSUP_INVALID_ARGUMENT) {
    fprintf(stderr, "error: an out-of-range parameter index was not reported\n");
    goto done;
  }

  surfsup_status s = surfsup_problem_optimize(problem, argv[3], on_progress, &state, theta, &J);
  if (s != SURFSUP_OK && s != SURFSUP_STOPPED) {
    check(s, "optimising");
    goto done;
  }
  printf("optimiser %s after %d evaluations: J = %.6g\n", s == SURFSUP_STOPPED ? "stopped" : "finished", state.seen, J);
  char mesh[4096];
  snprintf(mesh, sizeof mesh, "%s/final_from_c.stl", argv[3]);
  if (check(surfsup_problem_export_mesh(problem, mesh, 48), "exporting the mesh")) goto done;
  printf("wrote %s\n", mesh);
  rc = 0;
done:
  surfsup_problem_free(problem);
  surfsup_model_free(model);
  return rc;
}
