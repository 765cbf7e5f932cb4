#include "design/optimizers.h"

#include <fmt/format.h>

#include "core/error.h"
#ifdef SURFSUP_HAVE_NLOPT
#include "design/nlopt_adapter.h"
#endif
#ifdef SURFSUP_HAVE_IPOPT
#include "design/ipopt_adapter.h"
#endif
#ifdef SURFSUP_HAVE_CERES
#include "design/ceres_adapter.h"
#endif

namespace surfsup::design {

std::vector<std::string> available_backends() {
  std::vector<std::string> out;
#ifdef SURFSUP_HAVE_NLOPT
  out.push_back("nlopt");
#endif
#ifdef SURFSUP_HAVE_IPOPT
  out.push_back("ipopt");
#endif
#ifdef SURFSUP_HAVE_CERES
  out.push_back("ceres");
#endif
  return out;
}

std::unique_ptr<Optimizer> make_optimizer(const OptimizerSpec& spec, int num_linear, int num_rollout_rows) {
  (void)num_linear;
  (void)num_rollout_rows;
#ifdef SURFSUP_HAVE_NLOPT
  if (spec.backend == "nlopt") return std::make_unique<NloptOptimizer>(spec, num_linear, num_rollout_rows);
#endif
#ifdef SURFSUP_HAVE_IPOPT
  if (spec.backend == "ipopt") return std::make_unique<IpoptOptimizer>(spec);
#endif
#ifdef SURFSUP_HAVE_CERES
  if (spec.backend == "ceres") return std::make_unique<CeresOptimizer>(spec);
#endif
  std::string list;
  for (const auto& b : available_backends()) list += (list.empty() ? "" : ", ") + b;
  fail("{}: optimizer.backend: backend '{}' is not available in this build (available: {})", spec.where, spec.backend,
       list);
}

int rollout_rows(const Problem& p) {
  int n = 0;
  for (const auto& c : p.constraints) n += (c.lower ? 1 : 0) + (c.upper ? 1 : 0);
  return n;
}

namespace {
Problem validated(Problem p) {
  make_optimizer(p.optimizer, static_cast<int>(p.design.linear.size()), rollout_rows(p));
  return p;
}
}  // namespace

Problem load_problem(const std::filesystem::path& path) { return validated(parse_problem_file(path)); }
Problem load_problem_text(const std::string& text, const std::string& source) {
  return validated(parse_problem_text(text, source));
}

}  // namespace surfsup::design
