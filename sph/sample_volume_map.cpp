#include "sph/sample_volume_map.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "core/error.h"
#include "sph/fine_lattice.h"

namespace surfsup::sph {
namespace {
constexpr int kTable = 6001;  // plane table entries over [-h, 2h]
constexpr int kHalf = 8;      // quadrature lattice: h / kHalf
}  // namespace

SampleVolumeMap::SampleVolumeMap(sdf::SdfPtr surface, const sdf::Aabb& domain, double particle_radius, double spacing,
                                 MapQuadrature quadrature)
    : surface_(std::move(surface)), r_(particle_radius), kernel_(4.0 * particle_radius) {
  if (!surface_) fail("volume map: null surface");
  if (!domain.bounded()) fail("volume map: the domain must be bounded");
  if (!(spacing > 0.0) || !std::isfinite(spacing)) fail("volume map: spacing {} must be positive", spacing);
  if (!(particle_radius > 0.0) || !std::isfinite(particle_radius))
    fail("volume map: particle radius {} must be positive", particle_radius);
  const double h = kernel_.support();
  const double w0 = kernel_.w_zero();
  auto gamma = [&](double F) { return F <= 0.0 ? 1.0 : (F < h ? kernel_.w(F) / w0 : 0.0); };

  // Plane table: 0.8 integral_{-h}^{h} pi (h^2 - t^2) gamma(phi + t) dt by composite Simpson.
  table_step_ = 3.0 * h / (kTable - 1);
  plane_.resize(kTable);
  for (int k = 0; k < kTable; ++k) {
    const double phi = -h + k * table_step_;
    const int m = 400;
    const double dt = 2.0 * h / m;
    double sum = 0.0;
    for (int q = 0; q <= m; ++q) {
      const double t = -h + q * dt;
      const double wgt = (q == 0 || q == m) ? 1.0 : (q % 2 ? 4.0 : 2.0);
      sum += wgt * std::numbers::pi * (h * h - t * t) * gamma(phi + t);
    }
    plane_[k] = 0.8 * sum * dt / 3.0;
  }

  // Grid over the domain grown by h (+ 2 nodes), cut to the solid's own bounds (grown by 2h + 2 nodes).
  const Eigen::Vector3d grow = Eigen::Vector3d::Constant(h + 2 * spacing);
  sdf::Aabb box{domain.lo - grow, domain.hi + grow};
  const sdf::Aabb sb = surface_->bounds();
  if (sb.bounded()) {
    const Eigen::Vector3d g2 = Eigen::Vector3d::Constant(2.0 * h + 2 * spacing);
    box.lo = box.lo.cwiseMax(sb.lo - g2);
    box.hi = box.hi.cwiseMin(sb.hi + g2);
  }
  grid_ = GridSpline::covering(box, spacing);
  const Eigen::Vector3i& dims = grid_.dims;
  const Eigen::Index n = grid_.size();
  F_.assign(static_cast<std::size_t>(n), 0.0);
  V_.assign(static_cast<std::size_t>(n), 0.0);
  std::vector<Eigen::Vector3d> normal(static_cast<std::size_t>(n), Eigen::Vector3d::UnitZ());
  const sdf::Sdf& f = *surface_;
  if (f.prefers_batches()) {
    sdf::Points nodes(n, 3);
    for (Eigen::Index idx = 0; idx < n; ++idx) nodes.row(idx) = grid_.node(idx).transpose();
    Eigen::VectorXd Fv;
    sdf::Points G;
    f.values_and_gradients(nodes, Fv, G);
    for (Eigen::Index idx = 0; idx < n; ++idx) {
      F_[static_cast<std::size_t>(idx)] = Fv[idx];
      normal[static_cast<std::size_t>(idx)] = G.row(idx).transpose();
    }
  } else {
#pragma omp parallel for schedule(static)
    for (Eigen::Index idx = 0; idx < n; ++idx) {
      const Eigen::Vector3d x = grid_.node(idx);
      sdf::Vec3<sdf::Jet3> q;
      for (int a = 0; a < 3; ++a) q(a) = sdf::Jet3(x(a), a);
      const sdf::Jet3 J = f.eval(q, -1);
      F_[static_cast<std::size_t>(idx)] = J.a;
      normal[static_cast<std::size_t>(idx)] = Eigen::Vector3d(J.v[0], J.v[1], J.v[2]);
    }
  }

  // Ball lattice of spacing delta = h / kHalf (offsets, and index offsets on the fine lattice).
  const double delta = h / kHalf, cell = 0.8 * delta * delta * delta;
  const double ratio = spacing / delta;
  const int m = static_cast<int>(std::lround(ratio));
  const Eigen::Vector3i fine_dims = (dims.array() - 1) * m + 2 * kHalf + 1;
  const double fine_count = static_cast<double>(fine_dims.x()) * fine_dims.y() * fine_dims.z();
  // Where the node spacing is a whole multiple of delta the balls of all nodes sample one fine
  // lattice, whose gamma is tabulated once (the direct quadrature's values up to the rounding of the
  // points' coordinates).
  shared_ = quadrature == MapQuadrature::kShared && m >= 1 && std::abs(ratio - m) <= 1e-12 * ratio &&
            fine_count <= static_cast<double>(Eigen::Index(1) << 25);
  const Eigen::Index fy = fine_dims.x(), fz = static_cast<Eigen::Index>(fine_dims.x()) * fine_dims.y();
  std::vector<Eigen::Vector3d> offs;
  std::vector<Eigen::Index> fine_offset;
  for (int i = -kHalf; i <= kHalf; ++i)
    for (int j = -kHalf; j <= kHalf; ++j)
      for (int k = -kHalf; k <= kHalf; ++k) {
        const Eigen::Vector3d s = delta * Eigen::Vector3d(i, j, k);
        if (s.norm() >= h) continue;
        offs.push_back(s);
        fine_offset.push_back(i + j * fy + k * fz);
      }
  std::vector<double> fine_gamma;
  if (shared_) fine_gamma = tabulate_on_lattice<double>(f, grid_.origin, delta, kHalf, fine_dims, gamma);
  // A sample at x (0 < F(x) < h) reads nodes within 2 sqrt(3) spacings of x, whose F lies in
  // (-2 sqrt(3) spacing, h + 2 sqrt(3) spacing) (F is 1-Lipschitz): those are integrated, the others
  // get the plane value.
  const double reach = 2.0 * std::sqrt(3.0) * spacing;
  int integrated = 0;
#pragma omp parallel for schedule(dynamic, 64) reduction(+ : integrated)
  for (Eigen::Index idx = 0; idx < n; ++idx) {
    const double phi = F_[static_cast<std::size_t>(idx)];
    double& out = V_[static_cast<std::size_t>(idx)];
    out = plane_volume(phi);
    if (phi <= -reach || phi >= h + reach) continue;
    Eigen::Vector3d nrm = normal[static_cast<std::size_t>(idx)];
    const double len = nrm.norm();
    nrm = len > 0 ? Eigen::Vector3d(nrm / len) : Eigen::Vector3d::UnitZ();
    const Eigen::Vector3i c = grid_.index(idx);
    const Eigen::Index centre = (m * c.x() + kHalf) + (m * c.y() + kHalf) * fy + (m * c.z() + kHalf) * fz;
    const Eigen::Vector3d x = grid_.node(idx);
    double diff = 0.0;
    for (std::size_t q = 0; q < offs.size(); ++q) {
      double solid;
      if (shared_) {
        solid = fine_gamma[static_cast<std::size_t>(centre + fine_offset[q])];
      } else {
        const Eigen::Vector3d y = x + offs[q];
        solid = gamma(f.eval(sdf::Vec3<double>(y.x(), y.y(), y.z()), -1));
      }
      diff += solid - gamma(phi + nrm.dot(offs[q]));
    }
    out = std::max(out + cell * diff, 0.0);
    ++integrated;
  }
  integrated_ = integrated;
}

double SampleVolumeMap::plane_volume(double phi) const {
  const double h = kernel_.support();
  if (phi <= -h) return plane_.front();
  if (phi >= 2.0 * h) return 0.0;
  const double u = (phi + h) / table_step_;
  const int k = std::min(static_cast<int>(u), kTable - 2);
  const double t = u - k;
  return (1.0 - t) * plane_[k] + t * plane_[k + 1];
}

double SampleVolumeMap::volume(const Eigen::Vector3d& x) const {
  double v;
  return grid_.eval(V_, x, v, nullptr) ? v : 0.0;
}

bool SampleVolumeMap::sample(const Eigen::Vector3d& x, BoundarySample& s) const {
  const double h = kernel_.support();
  double F, V;
  Eigen::Vector3d gF;
  if (!grid_.eval(F_, x, F, &gF)) return false;
  if (!(F > 0.0 && F < h)) return false;
  const double len = gF.norm();
  if (!(len > 1e-9)) return false;
  if (!grid_.eval(V_, x, V, nullptr) || !(V > 0.0)) return false;  // V W'(d) n: no dV/dx
  const double d = std::max(F + 0.5 * r_, 2.0 * r_);
  s.psi = V * kernel_.w(d);
  if (!(s.psi > 0.0)) return false;
  s.grad_psi = (V * kernel_.dw(d) / len) * gF;
  return true;
}

std::shared_ptr<const SampleVolumeMap> cached_sample_volume_map(const sdf::SdfPtr& surface, const sdf::Aabb& domain,
                                                                double particle_radius, double spacing) {
  const std::string key = boundary_map_key("sample", *surface, domain, {particle_radius, spacing});
  return std::static_pointer_cast<const SampleVolumeMap>(cached_boundary_map(
      key, [&] { return std::make_shared<const SampleVolumeMap>(surface, domain, particle_radius, spacing); }));
}

}  // namespace surfsup::sph
