#include "ad/adam.h"

#include <cmath>

#include "core/error.h"

namespace surfsup::ad {

double AdamSettings::learning_rate(std::int64_t step) const {
  return (lr_initial - lr_final) * std::pow(decay, static_cast<double>(step) / decay_steps) + lr_final;
}

void AdamSettings::validate() const {
  if (!(lr_initial > 0) || !std::isfinite(lr_initial)) fail("learning rate initial = {} must be positive", lr_initial);
  if (!(lr_final >= 0) || lr_final > lr_initial) fail("learning rate final = {} must lie in [0, initial]", lr_final);
  if (!(decay > 0 && decay <= 1)) fail("learning rate decay = {} must lie in (0, 1]", decay);
  if (!(decay_steps > 0)) fail("learning rate decay_steps = {} must be positive", decay_steps);
  if (!(beta1 >= 0 && beta1 < 1) || !(beta2 >= 0 && beta2 < 1)) fail("Adam betas ({}, {}) must lie in [0, 1)", beta1, beta2);
  if (!(eps > 0)) fail("Adam eps = {} must be positive", eps);
  if (!(clip_norm >= 0) || !std::isfinite(clip_norm)) fail("clip_norm = {} must be >= 0 (0: off)", clip_norm);
}

Adam::Adam(const AdamSettings& settings, Eigen::Index size)
    : settings_(settings), m_(Eigen::VectorXf::Zero(size)), v_(Eigen::VectorXf::Zero(size)) {
  settings_.validate();
}

double Adam::step(Eigen::Ref<Eigen::VectorXf> x, const Eigen::Ref<const Eigen::VectorXf>& g) {
  if (x.size() != m_.size() || g.size() != m_.size())
    fail("Adam::step: {} parameters and {} gradients for a state of {}", x.size(), g.size(), m_.size());
  double sq = 0;
  for (Eigen::Index i = 0; i < g.size(); ++i) sq += double(g[i]) * double(g[i]);
  const double norm = std::sqrt(sq);
  const double scale = settings_.clip_norm > 0 && norm > settings_.clip_norm ? settings_.clip_norm / norm : 1.0;
  const double t = static_cast<double>(step_ + 1);
  const double lr = settings_.learning_rate(step_);
  const double c1 = 1.0 / (1.0 - std::pow(settings_.beta1, t));
  const double c2 = 1.0 / (1.0 - std::pow(settings_.beta2, t));
  const float b1 = static_cast<float>(settings_.beta1), b2 = static_cast<float>(settings_.beta2);
  for (Eigen::Index i = 0; i < g.size(); ++i) {
    const float gi = static_cast<float>(g[i] * scale);
    m_[i] = b1 * m_[i] + (1 - b1) * gi;
    v_[i] = b2 * v_[i] + (1 - b2) * gi * gi;
    const double mh = m_[i] * c1, vh = v_[i] * c2;
    x[i] -= static_cast<float>(lr * mh / (std::sqrt(vh) + settings_.eps));
  }
  ++step_;
  return norm;
}

void Adam::restore(std::int64_t step, const Eigen::VectorXf& m, const Eigen::VectorXf& v) {
  if (step < 0) fail("Adam::restore: step {} is negative", step);
  if (m.size() != m_.size() || v.size() != v_.size())
    fail("Adam::restore: state of {} and {} values for {} parameters", m.size(), v.size(), m_.size());
  step_ = step;
  m_ = m;
  v_ = v;
}

}  // namespace surfsup::ad
