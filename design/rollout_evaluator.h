#pragma once
// RolloutEvaluator: the Evaluator (design/objective.h) of a design problem with a learned
// simulator. J(theta) and the rollout constraints g_j(theta) are trajectory objectives
// (design/objectives.h) of the model's rollout from the problem's initial state with the design
// surface at theta; gradients come from the adjoint rollout (model/adjoint_rollout.h): one
// reverse pass for J and one per rollout constraint. Without a gradient, one forward rollout
// serves J and every constraint.
//
// The solid the network sees is the design surface alone, or the union (sdf::Csg) of the design
// surface (child 0) and the problem's fixed surfaces; dJ/dtheta is restricted to the free
// parameters. Initial state: the fluid blocks at rest or with their velocity (m/s, converted to
// m per frame), history by constant velocity (model::history_from_velocity).
// Ensemble ([scene] ensemble = K): J, g_j and their gradients are the means over K rollouts from
// the K initial states of design::initial_state; the first failing copy's status fails the
// evaluation. K = 1 is bitwise the single rollout.
// Prior ([objective.prior], design/problem.h): its log-density is added to J after the rollouts
// (subtracted when minimising), its gradient to dJ/dtheta.
// Statuses: a shape that set_params rejects is kInvalidShape; a non-finite rollout kNonFinite.
// Particles leaving the container are recorded by the model's rollout but do not fail an
// evaluation (the projection keeps particles out of the solid).
// Not thread-safe (one per concurrent run; the model is shared read-only).
#include <memory>
#include <string>
#include <vector>

#include "design/design_space.h"
#include "design/objective.h"
#include "design/objectives.h"
#include "design/problem.h"
#include "model/model.h"
#include "model/rollout.h"

namespace surfsup::design {

// The problem's [[output.metrics]] as trajectory objectives (weight 1 each), in order: shared by
// the evaluator and the SPH verification (design/run.h).
std::vector<TrajectoryObjective> metric_objectives(const Problem& problem);

template <class T>
class RolloutEvaluator final : public Evaluator {
 public:
  // `model` must outlive the evaluator. Throws Error if the problem does not match the model.
  RolloutEvaluator(const Problem& problem, const model::Model<T>& model);

  int num_constraints() const override { return static_cast<int>(constraints_.size()); }
  EvaluatorResult evaluate(const Eigen::VectorXd& theta, bool gradient) override;

  // Bounds of the rollout constraints, for the Objective.
  std::vector<ConstraintBounds> constraint_bounds() const;
  const DesignSpace& space() const { return space_; }
  const TrajectoryObjective& objective() const { return objective_; }
  const std::vector<TrajectoryObjective>& constraints() const { return constraints_; }

  // The forward rollout at theta (all frames) from ensemble copy `copy`, e.g. for pictures and
  // ParaView files. Throws Error if theta is not a valid shape.
  model::RolloutResult rollout_at(const Eigen::VectorXd& theta, int copy = 0);
  // The mean wall time (s) of one model step from copy 0's initial state at theta: one warm-up
  // step, then `steps` timed, each from the initial history (GEMMs serial, as in rollouts). The
  // unit of design::estimate_run. Throws Error if theta is not a valid shape.
  double step_seconds(const Eigen::VectorXd& theta, int steps = 3);
  // The problem's [[output.metrics]] at theta, each the mean over the ensemble's rollouts; NaN
  // where a rollout is non-finite. Throws Error if theta is not a valid shape.
  std::vector<double> metrics_at(const Eigen::VectorXd& theta);
  // The design surface at theta (a fresh copy).
  sdf::SdfPtr surface_at(const Eigen::VectorXd& theta) const;
  // Throws Error "<what>: the design violates its bounds or linear constraints by v" or the
  // shape's own error if theta is not a design the problem allows.
  void check_design(const Eigen::VectorXd& theta, const std::string& what) const;
  const Positions& initial_positions() const { return x0_.front(); }

 private:
  const Problem& problem_;
  const model::Model<T>& model_;
  DesignSpace space_;
  TrajectoryObjective objective_;
  std::vector<TrajectoryObjective> constraints_;
  std::vector<TrajectoryObjective> metrics_;  // [[output.metrics]], weight 1
  std::vector<std::pair<std::optional<double>, std::optional<double>>> bounds_;
  sdf::SdfPtr design_;  // mutated by set_params
  sdf::SdfPtr solid_;   // design_ or the union with the fixed surfaces
  std::vector<int> which_;
  std::vector<Positions> x0_, v0_;  // per ensemble copy; v0 in m per frame
  // Copy `copy`'s initial history (constant velocity), the model's history length.
  std::vector<Positions> history_of(int copy) const;
  model::RolloutOptions options_;
};

extern template class RolloutEvaluator<float>;
extern template class RolloutEvaluator<double>;

}  // namespace surfsup::design
