#include "sdf/signed_samples.h"

#include <cmath>
#include <random>

#include "sdf/mesh_distance.h"
#include "sdf/winding_number.h"

namespace surfsup::sdf {

Points uniform_box(int n, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Points p(n, 3);
  for (int i = 0; i < n; ++i)
    for (int a = 0; a < 3; ++a) p(i, a) = lo[a] + (hi[a] - lo[a]) * u(rng);
  return p;
}

Points jitter(const Points& p, double sigma_a, double sigma_b, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> nd(0.0, 1.0);
  Points out = p;
  for (Eigen::Index i = 0; i < p.rows(); ++i) {
    const double s = i % 2 ? sigma_b : sigma_a;
    for (int a = 0; a < 3; ++a) out(i, a) += s * nd(rng);
  }
  return out;
}

Eigen::VectorXd signed_distances(const MeshDistance& md, const Points& p) {
  Eigen::VectorXd d, w;
  md.signed_distances(p, d);
  WindingNumberTree(md.mesh()).evaluate(p, w);
  for (Eigen::Index i = 0; i < d.size(); ++i) d[i] = std::abs(w[i]) > 0.5 ? -std::abs(d[i]) : std::abs(d[i]);
  return d;
}

}  // namespace surfsup::sdf
