#pragma once
// Particle scenes shared by the model/ tests: random histories and the benchmark lattice.
#include <array>
#include <random>
#include <vector>

#include "model/features.h"
#include "model/radius_graph.h"
#include "sdf/primitives.h"

namespace surfsup::model::test {

// num_frames positions of n particles uniform in [lo, lo + size]^3, each moving with its own
// random velocity (up to max_step per frame per axis) plus jitter of the same size.
inline std::vector<Positions> random_history(Eigen::Index n, int num_frames, double lo, double size,
                                             double max_step, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::uniform_real_distribution<double> s(-max_step, max_step);
  Positions base(n, 3), vel(n, 3);
  for (Eigen::Index i = 0; i < n; ++i) {
    for (int d = 0; d < 3; ++d) {
      base(i, d) = lo + size * u(rng);
      vel(i, d) = s(rng);
    }
  }
  std::vector<Positions> history;
  for (int k = 0; k < num_frames; ++k) {
    Positions p = base + static_cast<double>(k - num_frames + 1) * vel;
    for (Eigen::Index i = 0; i < n; ++i) {
      for (int d = 0; d < 3; ++d) p(i, d) += 0.5 * s(rng);
    }
    history.push_back(p);
  }
  return history;
}

// The benchmark scene: a 13^3 lattice of spacing 0.025 m in the unit-cube container, centred at
// (0.5, 0.5, 0.5), falling 1 mm per frame for 6 frames (the spacing is the same in every frame).
inline constexpr int kLatticeSide = 13;
inline constexpr double kLatticeSpacing = 0.025;
inline constexpr double kLatticeRadius = 0.045;

inline std::vector<Positions> lattice_history(int side = kLatticeSide, double spacing = kLatticeSpacing,
                                              int num_frames = 6) {
  const double origin = 0.5 - 0.5 * spacing * (side - 1);
  Positions base(side * side * side, 3);
  Eigen::Index i = 0;
  for (int x = 0; x < side; ++x) {
    for (int y = 0; y < side; ++y) {
      for (int z = 0; z < side; ++z, ++i) base.row(i) << origin + x * spacing, origin + y * spacing, origin + z * spacing;
    }
  }
  std::vector<Positions> history;
  for (int k = 0; k < num_frames; ++k) {
    Positions p = base;
    p.col(2).array() -= 1e-3 * (num_frames - 1 - k);
    history.push_back(p);
  }
  return history;
}

// F and grad F of a sphere of radius 0.2 centred at (0.5, 0.5, 0.15), at p.
struct SdfSample {
  Eigen::VectorXd values;
  Positions gradients;
};
inline SdfSample sphere_sdf(const Positions& p) {
  const sdf::Sphere sphere(0.2);
  Positions local = p;
  local.rowwise() -= Eigen::RowVector3d(0.5, 0.5, 0.15);
  SdfSample s;
  sphere.values_and_gradients(local, s.values, s.gradients);
  return s;
}

}  // namespace surfsup::model::test
