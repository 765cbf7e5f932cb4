#pragma once
// DifferenceGradient: an Evaluator whose gradient is the central difference of another
// evaluator's values at a design-scale step ([optimizer] gradient = "differences").
//
// Why: over a long horizon a learned rollout is chaotic and its objective is discontinuous at
// scales far below a design step (results/design/landscapes.md: the funnel's 200-step J jumps
// by up to 0.012 between designs 0.1 % of the range apart, where the particle crosses the
// SDF's crease, and the exact adjoint of one rollout reaches 1e3-1e7 at a third of the grid).
// The adjoint is the derivative of one strand; the optimiser needs the slope of J over a design
// step. The difference at step h is that slope: it is the exact derivative of J smoothed by a
// box of width 2h, and its variance is bounded by J's own.
//
// For parameter i, h_i = step (upper_i - lower_i), the difference (J(a) - J(b)) / (a_i - b_i)
// with a_i = theta_i + h_i, b_i = theta_i - h_i; a side beyond its bound, or whose evaluation
// fails, is replaced by theta itself (a one-sided difference). The rollout constraints' gradients
// come from the same evaluations. An ensemble ([scene] ensemble = K) uses the same K initial
// states at every point, so the difference sees J's change with the design and not the jitter's.
// A gradient costs 1 + 2 dim evaluations of `inner` without its gradient; a value alone costs
// one. If both sides of a parameter fail, the result takes the first failure's status.
// Not thread-safe (as `inner`).
#include <memory>

#include <Eigen/Core>

#include "design/design_space.h"
#include "design/objective.h"
#include "design/problem.h"

namespace surfsup::design {

class DifferenceGradient final : public Evaluator {
 public:
  // `inner` must outlive this. lower/upper: the parameters' bounds (theta units, dim each);
  // step in (0, 0.5]: the fraction of each range. Throws Error on inconsistent arguments.
  DifferenceGradient(Evaluator& inner, Eigen::VectorXd lower, Eigen::VectorXd upper, double step);

  int num_constraints() const override { return inner_.num_constraints(); }
  // grad and constraint_grad overwritten (never added to).
  EvaluatorResult evaluate(const Eigen::VectorXd& theta, bool gradient) override;

  double step() const { return step_; }

 private:
  Evaluator& inner_;
  Eigen::VectorXd lower_, upper_;
  double step_;
};

// The optimiser's gradient source for a problem: differences of `inner` over `space`'s bounds at
// the problem's difference_step when its [optimizer] says gradient = "differences", else null
// (use `inner`, the adjoint, itself). `inner` and `space` must outlive the result.
std::unique_ptr<DifferenceGradient> differences_for(const OptimizerSpec& optimizer, Evaluator& inner,
                                                    const DesignSpace& space);

}  // namespace surfsup::design
