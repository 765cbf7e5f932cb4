#include "design/rollout_evaluator.h"

#include <chrono>
#include <cmath>
#include <limits>

#include <fmt/format.h>

#include "core/error.h"
#include "model/adjoint_rollout.h"
#include "model/serial_gemm.h"
#include "model/simulator.h"
#include "sdf/csg.h"

namespace surfsup::design {

std::vector<TrajectoryObjective> metric_objectives(const Problem& problem) {
  std::vector<TrajectoryObjective> out;
  for (const auto& [name, spec] : problem.output.metrics) {
    TermSpec t = spec;
    t.weight = 1.0;
    out.emplace_back(std::vector<TermSpec>{t}, problem.scene.steps);
  }
  return out;
}

template <class T>
RolloutEvaluator<T>::RolloutEvaluator(const Problem& problem, const model::Model<T>& model)
    : problem_(problem), model_(model), space_(problem.design),
      objective_(problem.objective.terms, problem.scene.steps) {
  check_against_model(problem, model.config());
  for (const ConstraintSpec& c : problem.constraints) {
    TermSpec t = c.term;
    t.weight = 1.0;
    constraints_.emplace_back(std::vector<TermSpec>{t}, problem.scene.steps);
    bounds_.emplace_back(c.lower, c.upper);
  }
  metrics_ = metric_objectives(problem);
  design_ = problem.design.make_surface();
  SphSceneParts parts = sph_scene_parts(problem.scene, nullptr);
  int offset = 0;
  if (parts.surfaces.empty()) {
    solid_ = design_;
  } else {
    std::vector<sdf::SdfPtr> children{design_};
    children.insert(children.end(), parts.surfaces.begin(), parts.surfaces.end());
    solid_ = std::make_shared<sdf::Csg>(sdf::CsgOp::kUnion, children);
    int in_children = 0;
    for (const auto& c : children) in_children += c->num_params();
    offset = solid_->num_params() - in_children;  // the union's own parameters come first
  }
  for (int i : space_.sdf_indices()) which_.push_back(offset + i);
  x0_.resize(static_cast<std::size_t>(problem.scene.ensemble));
  v0_.resize(x0_.size());
  for (int k = 0; k < problem.scene.ensemble; ++k) {
    initial_state(problem.scene, x0_[static_cast<std::size_t>(k)], v0_[static_cast<std::size_t>(k)], k);
    v0_[static_cast<std::size_t>(k)] *= problem.scene.dt;
  }
  options_.simulator.project = true;
  options_.stop_on_leave = false;
}

template <class T>
std::vector<ConstraintBounds> RolloutEvaluator<T>::constraint_bounds() const {
  std::vector<ConstraintBounds> out;
  for (std::size_t j = 0; j < bounds_.size(); ++j)
    out.push_back({bounds_[j].first, bounds_[j].second,
                   fmt::format("{}[{}]", problem_.constraints[j].term.type, j)});
  return out;
}

template <class T>
sdf::SdfPtr RolloutEvaluator<T>::surface_at(const Eigen::VectorXd& theta) const {
  sdf::SdfPtr s = problem_.design.make_surface();
  space_.apply(theta, *s);
  return s;
}

template <class T>
void RolloutEvaluator<T>::check_design(const Eigen::VectorXd& theta, const std::string& what) const {
  const double v = space_.violation(theta);
  if (v > 0) fail("{}: the design violates its bounds or linear constraints by {}", what, v);
  surface_at(theta);  // throws if not a valid shape
}

namespace {

model::TrajectoryObjective as_model_objective(const TrajectoryObjective& J) {
  model::TrajectoryObjective out;
  out.frames = J.frames();
  const std::vector<int> frames = out.frames;
  out.evaluate = [&J, frames](std::span<const Positions> x, std::span<Positions> dJ_dx) {
    double v = 0;
    Positions g;
    for (std::size_t i = 0; i < frames.size(); ++i) {
      v += J.eval_frame(frames[i], x[i], &g);
      dJ_dx[i] += g;
    }
    return v;
  };
  return out;
}

EvalStatus status_of(const model::RolloutStatus& s) {
  return s.code == model::RolloutStatusCode::kNonFinite ? EvalStatus::kNonFinite : EvalStatus::kDiverged;
}

}  // namespace

template <class T>
std::vector<Positions> RolloutEvaluator<T>::history_of(int copy) const {
  const auto k = static_cast<std::size_t>(copy);
  return model::history_from_velocity(x0_[k], v0_[k], model_.config().features.num_velocities);
}

template <class T>
model::RolloutResult RolloutEvaluator<T>::rollout_at(const Eigen::VectorXd& theta, int copy) {
  if (copy < 0 || copy >= static_cast<int>(x0_.size()))
    fail("rollout_at: ensemble copy {} is outside 0..{}", copy, x0_.size() - 1);
  space_.apply(theta, *design_);
  const std::vector<Positions> history = history_of(copy);
  return model::rollout(model_, solid_.get(), std::span<const Positions>(history), problem_.scene.steps, options_);
}

template <class T>
double RolloutEvaluator<T>::step_seconds(const Eigen::VectorXd& theta, int steps) {
  if (steps < 1) fail("step_seconds: steps {} must be positive", steps);
  space_.apply(theta, *design_);
  const std::vector<Positions> history = history_of(0);
  const model::SerialEigenGemm serial_gemm;
  model::Simulator<T> sim(model_, solid_.get(), nullptr, options_.simulator);
  Positions next;
  sim.step(history, next);  // warm-up: workspaces, graph buffers
  const auto t0 = std::chrono::steady_clock::now();
  for (int i = 0; i < steps; ++i) sim.step(history, next);
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() / steps;
}

template <class T>
std::vector<double> RolloutEvaluator<T>::metrics_at(const Eigen::VectorXd& theta) {
  std::vector<double> sum(metrics_.size(), 0.0);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (int k = 0; k < static_cast<int>(x0_.size()); ++k) {
    const model::RolloutResult ro = rollout_at(theta, k);
    if (ro.frames.size() != static_cast<std::size_t>(problem_.scene.steps) + 1) return std::vector<double>(metrics_.size(), nan);
    for (std::size_t j = 0; j < metrics_.size(); ++j) sum[j] += metrics_[j].eval(ro.frames, nullptr);
  }
  for (double& v : sum) v /= static_cast<double>(x0_.size());
  return sum;
}

template <class T>
EvaluatorResult RolloutEvaluator<T>::evaluate(const Eigen::VectorXd& theta, bool gradient) {
  EvaluatorResult r;
  try {
    space_.apply(theta, *design_);
  } catch (const Error& e) {
    r.status = EvalStatus::kInvalidShape;
    r.message = e.what();
    return r;
  }
  const int m = num_constraints(), n = space_.dim();
  const int copies = static_cast<int>(x0_.size());
  const auto copy_tag = [&](int k) { return copies > 1 ? fmt::format("ensemble copy {}: ", k) : std::string(); };
  r.value = 0.0;
  r.constraints = Eigen::VectorXd::Zero(m);
  if (!gradient) {
    for (int k = 0; k < copies; ++k) {
      const model::RolloutResult ro = rollout_at(theta, k);
      if (!ro.status.ok() && ro.status.code == model::RolloutStatusCode::kNonFinite) {
        r.status = status_of(ro.status);
        r.message = copy_tag(k) + ro.status.describe();
        return r;
      }
      r.value += objective_.eval(ro.frames, nullptr);
      for (int j = 0; j < m; ++j) r.constraints[j] += constraints_[static_cast<std::size_t>(j)].eval(ro.frames, nullptr);
    }
    r.value /= copies;
    r.constraints /= copies;
    r.value += problem_.objective.prior_term(theta, nullptr);
    return r;
  }
  model::AdjointOptions opts;
  opts.rollout = options_;
  const double horizon = problem_.optimizer.adjoint_horizon;
  if (horizon > 0.0) opts.damping = std::exp(-1.0 / horizon);
  const auto run = [&](int k, const TrajectoryObjective& J, double& value, Eigen::Ref<Eigen::VectorXd> grad) {
    const auto c = static_cast<std::size_t>(k);
    const model::AdjointResult a = model::adjoint_rollout_from_velocity(model_, solid_.get(), which_, x0_[c], v0_[c],
                                                                        problem_.scene.steps, as_model_objective(J), opts);
    if (!a.completed) {
      r.status = status_of(a.status);
      r.message = copy_tag(k) + a.status.describe();
      return false;
    }
    value += a.J;
    grad += a.dJ_dtheta;
    return true;
  };
  r.grad = Eigen::VectorXd::Zero(n);
  r.constraint_grad = Eigen::MatrixXd::Zero(m, n);
  for (int k = 0; k < copies; ++k) {
    if (!run(k, objective_, r.value, r.grad)) return r;
    for (int j = 0; j < m; ++j) {
      Eigen::VectorXd g = r.constraint_grad.row(j).transpose();
      if (!run(k, constraints_[static_cast<std::size_t>(j)], r.constraints[j], g)) return r;
      r.constraint_grad.row(j) = g.transpose();
    }
  }
  r.value /= copies;
  r.grad /= copies;
  r.constraints /= copies;
  r.constraint_grad /= copies;
  r.value += problem_.objective.prior_term(theta, &r.grad);
  return r;
}

template class RolloutEvaluator<float>;
template class RolloutEvaluator<double>;

}  // namespace surfsup::design
