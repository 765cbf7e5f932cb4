#pragma once
// The optimiser backends compiled into this build, by name, and problem loading with every check
// that does not need the model: parse_problem (design/problem.h) plus the backend's validation of
// [optimizer] (algorithm, options, constraint support).
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "design/optimizer.h"
#include "design/problem.h"

namespace surfsup::design {

// "nlopt", "ipopt", "ceres" as compiled in (each adapter is optional at build time).
std::vector<std::string> available_backends();
// Builds the backend of `spec` for a problem with these constraint counts. Throws Error naming
// the file and key on an unknown or missing backend, algorithm or option.
std::unique_ptr<Optimizer> make_optimizer(const OptimizerSpec& spec, int num_linear, int num_rollout_rows);
// Rollout-constraint rows of a problem (one per finite bound).
int rollout_rows(const Problem& p);

// parse_problem_* and make_optimizer's validation (the optimiser is built once and dropped).
Problem load_problem(const std::filesystem::path& path);
Problem load_problem_text(const std::string& text, const std::string& source);

}  // namespace surfsup::design
