#include "model/free_fall_response.h"

#include <cmath>
#include <limits>
#include <random>

#include "core/error.h"
#include "model/free_fall_window.h"
#include "model/rollout.h"
#include "model/simulator.h"

namespace surfsup::model {
namespace {

// Centre-of-mass acceleration along g of one step (next from history), in units of |g|.
double step_accel(const std::vector<Positions>& history, const Positions& next, const Eigen::Vector3d& g) {
  const std::size_t K = history.size() - 1;
  const Positions a = next - 2 * history[K] + history[K - 1];
  return a.colwise().mean().dot(g) / g.squaredNorm();
}

}  // namespace

NeighbourMotion neighbour_motion(const Positions& x, const Positions& a, double radius) {
  NeighbourMotion m;
  m.neighbours.assign(static_cast<std::size_t>(x.rows()), 0);
  const double r2 = radius * radius;
  for (Eigen::Index i = 0; i < x.rows(); ++i)
    for (Eigen::Index j = i + 1; j < x.rows(); ++j) {
      const Eigen::RowVector3d d = x.row(i) - x.row(j);
      const double d2 = d.squaredNorm();
      if (d2 >= r2) continue;
      ++m.neighbours[static_cast<std::size_t>(i)];
      ++m.neighbours[static_cast<std::size_t>(j)];
      if (d2 == 0.0) continue;
      const Eigen::RowVector3d da = a.row(i) - a.row(j);
      m.separation += da.dot(d) / std::sqrt(d2);
      m.relative_rms += da.squaredNorm();
      ++m.pairs;
    }
  if (m.pairs > 0) {
    m.separation /= static_cast<double>(m.pairs);
    m.relative_rms = std::sqrt(m.relative_rms / static_cast<double>(m.pairs));
  }
  return m;
}

double FreeFallResponse::fixed_point() const {
  const double k = history();
  return k == 1.0 ? std::numeric_limits<double>::quiet_NaN() : configuration / (1.0 - k);
}

FreeFallResponse free_fall_response(const Model<float>& model, const std::vector<Positions>& frames,
                                    const sdf::Sdf* surface, const Positions* surface_particles,
                                    const Eigen::Vector3d& container_lo, const Eigen::Vector3d& container_hi,
                                    const Eigen::Vector3d& gravity, double noise_std, std::uint64_t seed,
                                    int min_window) {
  const int K = model.config().features.num_velocities;
  if (static_cast<int>(frames.size()) < K + 3)
    fail("free fall: the trajectory has {} frames, at least {} are needed", frames.size(), K + 3);
  const Eigen::Vector3d g = gravity * (model.config().dt * model.config().dt);
  const std::vector<Positions> truth(frames.begin() + K, frames.end());
  FreeFallResponse r;
  const int last =
      free_fall_window_end(truth, surface, container_lo, container_hi, model.config().features.radius);
  if (last < std::max(min_window, 2)) return r;
  r.window = last;
  r.truth = com_acceleration_along_g(truth, last, g);

  Simulator<float> sim(model, surface, surface_particles);
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  const double step_std = noise_std / std::sqrt(static_cast<double>(K));
  Positions next;
  for (int t = 0; t < last; ++t) {  // rollout frame t + 1 from trajectory frames t .. t + K
    const std::vector<Positions> history(frames.begin() + t, frames.begin() + t + K + 1);
    sim.step(history, next);
    r.one_step += step_accel(history, next, g);
    {  // per particle, by neighbours within R (brute force: a free-fall block has a few hundred)
      const Positions& x = history[K];
      const Positions a = next - 2 * history[K] + history[K - 1];
      const NeighbourMotion nm = neighbour_motion(x, a, model.config().features.radius);
      for (Eigen::Index i = 0; i < x.rows(); ++i) {
        const int n = nm.neighbours[static_cast<std::size_t>(i)];
        const auto bin = static_cast<std::size_t>(std::min(n, FreeFallResponse::kMaxNeighbours));
        r.fall_by_neighbours[bin] += a.row(i).dot(g.transpose()) / g.squaredNorm();
        ++r.count_by_neighbours[bin];
      }
      r.separation += nm.separation / g.norm();
      r.relative_rms += nm.relative_rms / g.norm();
    }
    // Random-walk noise as training draws it (model/training.h): the oldest frame exact.
    std::vector<Positions> noisy = history;
    Positions n = Positions::Zero(next.rows(), 3), dn = n;
    for (int k = 1; k <= K; ++k) {
      for (Eigen::Index i = 0; i < dn.rows(); ++i)
        for (int d = 0; d < 3; ++d) dn(i, d) += step_std * normal(rng);
      n += dn;
      noisy[static_cast<std::size_t>(k)] += n;
    }
    sim.step(noisy, next);
    r.noisy += step_accel(noisy, next, g);
    // The same current frame and velocity, a history without acceleration.
    std::vector<Positions> constant = history;
    const Positions v = history[K] - history[K - 1];
    for (int k = 0; k < K; ++k) constant[static_cast<std::size_t>(k)] = history[K] - (K - k) * v;
    sim.step(constant, next);
    r.configuration += step_accel(constant, next, g);
    // The same history seen from a frame moving at -dv: every velocity (and the next step's) +dv.
    const auto shifted_fall = [&](const Eigen::Vector3d& dv_per_s) {
      const Eigen::RowVector3d dv = (dv_per_s * model.config().dt).transpose();  // m per frame
      std::vector<Positions> moved = history;
      for (int k = 0; k < K; ++k) moved[static_cast<std::size_t>(k)].rowwise() -= static_cast<double>(K - k) * dv;
      sim.step(moved, next);
      return step_accel(moved, next, g);
    };
    const double dv = 0.5;  // m/s
    const Eigen::Vector3d down = gravity.normalized(), side = Eigen::Vector3d::UnitX();
    r.velocity_slope_down += (shifted_fall(dv * down) - shifted_fall(-dv * down)) / (2 * dv);
    r.velocity_slope_side += (shifted_fall(dv * side) - shifted_fall(-dv * side)) / (2 * dv);
  }
  r.velocity_slope_down /= last;
  r.velocity_slope_side /= last;
  r.one_step /= last;
  r.separation /= last;
  r.relative_rms /= last;
  r.noisy /= last;
  r.configuration /= last;
  const std::vector<Positions> start(frames.begin(), frames.begin() + K + 1);
  const RolloutResult roll = rollout<float>(model, surface, start, last, {}, surface_particles);
  r.rollout = roll.steps_run() >= last ? com_acceleration_along_g(roll.frames, last, g)
                                       : std::numeric_limits<double>::quiet_NaN();
  return r;
}

}  // namespace surfsup::model
