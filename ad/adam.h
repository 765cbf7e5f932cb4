#pragma once
// Adam (Kingma & Ba 2015) on a flat parameter vector, with the GNS learning-rate schedule and
// optional clipping of the gradient's global norm.
//
//   lr(step) = (lr_initial - lr_final) * decay^(step / decay_steps) + lr_final
//   m <- b1 m + (1 - b1) g;  v <- b2 v + (1 - b2) g^2
//   x <- x - lr * (m / (1 - b1^t)) / (sqrt(v / (1 - b2^t)) + eps),   t = step + 1
// State (m, v, step) is plain data so a checkpoint restores it exactly; the update runs in a fixed
// element order, so results do not depend on the thread count.
#include <cstdint>

#include <Eigen/Core>

namespace surfsup::ad {

struct AdamSettings {
  double lr_initial = 1e-4;
  double lr_final = 1e-6;
  double decay = 0.1;
  double decay_steps = 5e6;
  double beta1 = 0.9, beta2 = 0.999, eps = 1e-8;
  double clip_norm = 0.0;  // > 0: scale g so that |g|_2 <= clip_norm

  double learning_rate(std::int64_t step) const;
  // Throws Error naming the offending field.
  void validate() const;
};

class Adam {
 public:
  Adam(const AdamSettings& settings, Eigen::Index size);

  // One update of x (size P) with gradient g (size P, not modified). Returns |g|_2 before clipping.
  double step(Eigen::Ref<Eigen::VectorXf> x, const Eigen::Ref<const Eigen::VectorXf>& g);

  std::int64_t steps() const { return step_; }
  const Eigen::VectorXf& m() const { return m_; }
  const Eigen::VectorXf& v() const { return v_; }
  // Restores a checkpointed state; throws Error on a size mismatch or negative step.
  void restore(std::int64_t step, const Eigen::VectorXf& m, const Eigen::VectorXf& v);

 private:
  AdamSettings settings_;
  std::int64_t step_ = 0;
  Eigen::VectorXf m_, v_;
};

}  // namespace surfsup::ad
