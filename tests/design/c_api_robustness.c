/* The C API cannot be crashed by its caller (issue "Reliability pass"): null and foreign handles,
 * null output pointers, calls after free, a double free, freeing the model before its problem,
 * and a progress callback that stops the run. Every call returns a status and a message.
 * Written in C, so that the C API is exercised as a C host sees it (and under the sanitizer build).
 * Usage: c_api_robustness TINY_MODEL PROBLEM.toml OUTPUT_DIR
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "design/surfsup.h"

static int failures = 0;

#define CHECK(cond)                                                          \
  do {                                                                       \
    if (!(cond)) {                                                           \
      fprintf(stderr, "%s:%d: CHECK failed: %s\n", __FILE__, __LINE__, #cond); \
      ++failures;                                                            \
    }                                                                        \
  } while (0)

/* The status, and a non-empty message naming the function for an error. */
static void expect_status(surfsup_status got, surfsup_status want, const char* fn, int line) {
  if (got != want) {
    fprintf(stderr, "line %d: %s returned %d, expected %d (%s)\n", line, fn, (int)got, (int)want, surfsup_last_error());
    ++failures;
  } else if (want != SURFSUP_OK && strstr(surfsup_last_error(), fn) == NULL && want == SURFSUP_INVALID_ARGUMENT) {
    fprintf(stderr, "line %d: %s: the message does not name the function: %s\n", line, fn, surfsup_last_error());
    ++failures;
  }
}
#define EXPECT(call, want, fn) expect_status((call), (want), (fn), __LINE__)

static int stop_at_second(int evaluation, double J, const double* theta, int dim, void* user_data) {
  (void)J;
  (void)theta;
  (void)dim;
  ++*(int*)user_data;
  return evaluation >= 1; /* nonzero: stop */
}

static char* read_text(const char* path) {
  FILE* f = fopen(path, "rb");
  if (!f) return NULL;
  fseek(f, 0, SEEK_END);
  long n = ftell(f);
  fseek(f, 0, SEEK_SET);
  char* s = (char*)malloc((size_t)n + 1);
  if (fread(s, 1, (size_t)n, f) != (size_t)n) n = 0;
  s[n] = '\0';
  fclose(f);
  return s;
}

/* The tiny problem's text, its [model] checkpoint set to the tiny model's path (the file names a
 * dummy, "unused-the-test-passes-the-model", which every test that reads it replaces). */
static char* problem_text(const char* problem_path, const char* model_path) {
  const char* key = "unused-the-test-passes-the-model";
  char* t = read_text(problem_path);
  if (!t) return NULL;
  char* at = strstr(t, key);
  if (!at) return t;
  size_t n = strlen(t) - strlen(key) + strlen(model_path) + 1;
  char* out = (char*)malloc(n);
  memcpy(out, t, (size_t)(at - t));
  strcpy(out + (at - t), model_path);
  strcat(out, at + strlen(key));
  free(t);
  return out;
}

int main(int argc, char** argv) {
  if (argc != 4) {
    fprintf(stderr, "usage: %s TINY_MODEL PROBLEM.toml OUTPUT_DIR\n", argv[0]);
    return 2;
  }
  char* text = problem_text(argv[2], argv[1]);
  CHECK(text != NULL);
  double theta[2] = {0.15, 0.05}, grad[2], J = 0;
  const char* name = NULL;

  /* Null everything. */
  EXPECT(surfsup_model_load(NULL, NULL), SURFSUP_INVALID_ARGUMENT, "surfsup_model_load");
  surfsup_model* m = NULL;
  EXPECT(surfsup_model_load(argv[1], NULL), SURFSUP_INVALID_ARGUMENT, "surfsup_model_load");
  EXPECT(surfsup_problem_load_string(text, "t", NULL, NULL), SURFSUP_INVALID_ARGUMENT, "surfsup_problem_load_string");
  EXPECT(surfsup_problem_evaluate(NULL, theta, &J, grad), SURFSUP_INVALID_ARGUMENT, "surfsup_problem_evaluate");
  EXPECT(surfsup_problem_optimize(NULL, NULL, NULL, NULL, NULL, NULL), SURFSUP_INVALID_ARGUMENT, "surfsup_problem_optimize");
  EXPECT(surfsup_problem_current_design(NULL, theta), SURFSUP_INVALID_ARGUMENT, "surfsup_problem_current_design");
  EXPECT(surfsup_problem_set_design(NULL, theta), SURFSUP_INVALID_ARGUMENT, "surfsup_problem_set_design");
  EXPECT(surfsup_problem_export_mesh(NULL, "x.stl", 16), SURFSUP_INVALID_ARGUMENT, "surfsup_problem_export_mesh");
  EXPECT(surfsup_problem_parameter(NULL, 0, &name, NULL, NULL, NULL), SURFSUP_INVALID_ARGUMENT, "surfsup_problem_parameter");
  CHECK(surfsup_problem_dim(NULL) == -1);
  surfsup_model_free(NULL);
  surfsup_problem_free(NULL);

  /* Foreign handles: pointers to memory surfsup did not make (never read through). */
  double junk[64];
  memset(junk, 0xab, sizeof junk);
  surfsup_problem* foreign = (surfsup_problem*)junk;
  const surfsup_model* foreign_model = (const surfsup_model*)(junk + 8);
  EXPECT(surfsup_problem_evaluate(foreign, theta, &J, grad), SURFSUP_INVALID_ARGUMENT, "surfsup_problem_evaluate");
  CHECK(surfsup_problem_dim(foreign) == -1);
  surfsup_problem* p = NULL;
  EXPECT(surfsup_problem_load_string(text, "t", foreign_model, &p), SURFSUP_INVALID_ARGUMENT, "surfsup_problem_load_string");
  CHECK(p == NULL);
  surfsup_problem_free(foreign); /* ignored */
  surfsup_model_free((surfsup_model*)foreign_model);

  /* A real model and problem; null output pointers where outputs are required. */
  EXPECT(surfsup_model_load(argv[1], &m), SURFSUP_OK, "surfsup_model_load");
  EXPECT(surfsup_problem_load_string(text, "t", m, &p), SURFSUP_OK, "surfsup_problem_load_string");
  CHECK(surfsup_problem_dim(p) == 2);
  EXPECT(surfsup_problem_evaluate(p, NULL, &J, grad), SURFSUP_INVALID_ARGUMENT, "surfsup_problem_evaluate");
  EXPECT(surfsup_problem_evaluate(p, theta, NULL, grad), SURFSUP_INVALID_ARGUMENT, "surfsup_problem_evaluate");
  EXPECT(surfsup_problem_evaluate(p, theta, &J, NULL), SURFSUP_OK, "surfsup_problem_evaluate"); /* no gradient */
  EXPECT(surfsup_problem_current_design(p, NULL), SURFSUP_INVALID_ARGUMENT, "surfsup_problem_current_design");
  EXPECT(surfsup_problem_set_design(p, NULL), SURFSUP_INVALID_ARGUMENT, "surfsup_problem_set_design");
  EXPECT(surfsup_problem_export_mesh(p, NULL, 16), SURFSUP_INVALID_ARGUMENT, "surfsup_problem_export_mesh");
  EXPECT(surfsup_problem_export_mesh(p, "x.stl", 2), SURFSUP_INVALID_ARGUMENT, "surfsup_problem_export_mesh");
  EXPECT(surfsup_problem_parameter(p, 7, &name, NULL, NULL, NULL), SURFSUP_INVALID_ARGUMENT, "surfsup_problem_parameter");
  EXPECT(surfsup_problem_parameter(p, 0, NULL, NULL, NULL, NULL), SURFSUP_OK, "surfsup_problem_parameter");
  {
    const double nan_theta[2] = {NAN, 0.05};
    surfsup_status s = surfsup_problem_evaluate(p, nan_theta, &J, grad);
    CHECK(s != SURFSUP_OK && strlen(surfsup_last_error()) > 0);
  }

  /* The model freed first: the problem keeps its network. */
  surfsup_model_free(m);
  EXPECT(surfsup_problem_evaluate(p, theta, &J, grad), SURFSUP_OK, "surfsup_problem_evaluate");
  surfsup_problem* p2 = NULL;
  EXPECT(surfsup_problem_load_string(text, "t", m, &p2), SURFSUP_INVALID_ARGUMENT, "surfsup_problem_load_string");
  surfsup_model_free(m); /* double free: ignored */

  /* A callback that stops the run at the second evaluation: STOPPED, outputs written. */
  int calls = 0;
  double final_theta[2], final_J = 0;
  EXPECT(surfsup_problem_optimize(p, argv[3], stop_at_second, &calls, final_theta, &final_J), SURFSUP_STOPPED,
         "surfsup_problem_optimize");
  CHECK(calls == 2);
  {
    char path[4096];
    snprintf(path, sizeof path, "%s/history.h5", argv[3]);
    FILE* f = fopen(path, "rb");
    CHECK(f != NULL);
    if (f) fclose(f);
  }

  /* Calls after free. */
  surfsup_problem_free(p);
  EXPECT(surfsup_problem_evaluate(p, theta, &J, grad), SURFSUP_INVALID_ARGUMENT, "surfsup_problem_evaluate");
  EXPECT(surfsup_problem_set_design(p, theta), SURFSUP_INVALID_ARGUMENT, "surfsup_problem_set_design");
  EXPECT(surfsup_problem_optimize(p, NULL, NULL, NULL, NULL, NULL), SURFSUP_INVALID_ARGUMENT, "surfsup_problem_optimize");
  CHECK(surfsup_problem_dim(p) == -1);
  surfsup_problem_free(p); /* double free: ignored */

  free(text);
  if (failures) fprintf(stderr, "%d check(s) failed\n", failures);
  else printf("C API robustness: every call returned a status\n");
  return failures ? 1 : 0;
}
