#include "sph/volume_map.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numbers>

#include <fmt/format.h>

#include "core/error.h"
#include "sph/fine_lattice.h"

namespace surfsup::sph {
namespace {
constexpr int kTable = 4001;
}

PlaneIntegral::PlaneIntegral(const CubicKernel& kernel) : h_(kernel.support()), step_(2.0 * h_ / (kTable - 1)) {
  // A(z) = 2 pi integral_{|z|}^{h} W(s) s ds by composite Simpson on a fine sub-grid.
  auto area = [&](double z) {
    const double a = std::abs(z);
    if (a >= h_) return 0.0;
    const int m = 200;
    const double ds = (h_ - a) / m;
    double sum = 0.0;
    for (int k = 0; k <= m; ++k) {
      const double s = a + k * ds;
      const double wgt = (k == 0 || k == m) ? 1.0 : (k % 2 ? 4.0 : 2.0);
      sum += wgt * kernel.w(s) * s;
    }
    return 2.0 * std::numbers::pi * sum * ds / 3.0;
  };
  area_.resize(kTable);
  for (int k = 0; k < kTable; ++k) area_[k] = area(-h_ + k * step_);
  // psi(d) = integral_d^h A; accumulate from d = h downwards with the trapezoid rule on the fine
  // table, then normalise so that psi(-h) = 1 exactly (removes the quadrature's tiny scale error).
  psi_.assign(kTable, 0.0);
  for (int k = kTable - 2; k >= 0; --k) psi_[k] = psi_[k + 1] + 0.5 * step_ * (area_[k] + area_[k + 1]);
  const double total = psi_[0];
  for (double& p : psi_) p /= total;
  for (double& a : area_) a /= total;
}

double PlaneIntegral::psi(double d) const {
  if (d <= -h_) return 1.0;
  if (d >= h_) return 0.0;
  const double u = (d + h_) / step_;
  const int k = std::min(static_cast<int>(u), kTable - 2);
  const double t = u - k;
  // Integrate the linear interpolant of A exactly, so that dpsi is the derivative of psi.
  return psi_[k + 1] + step_ * (1.0 - t) * (0.5 * (1.0 - t) * area_[k] + 0.5 * (1.0 + t) * area_[k + 1]);
}

double PlaneIntegral::dpsi(double d) const {
  if (d <= -h_ || d >= h_) return 0.0;
  const double u = (d + h_) / step_;
  const int k = std::min(static_cast<int>(u), kTable - 2);
  const double t = u - k;
  return -((1.0 - t) * area_[k] + t * area_[k + 1]);
}

VolumeMap::VolumeMap(sdf::SdfPtr surface, const sdf::Aabb& domain, const CubicKernel& kernel, double spacing,
                     double offset, Quadrature quadrature)
    : surface_(std::move(surface)), h_(kernel.support()) {
  if (!surface_) fail("volume map: null surface");
  if (!domain.bounded()) fail("volume map: the domain must be bounded");
  if (!(spacing > 0.0) || !std::isfinite(spacing)) fail("volume map: spacing {} must be positive", spacing);
  if (!(offset >= 0.0 && offset < 2.0 * h_)) fail("volume map: offset {} must be in [0, 2 h = {})", offset, 2.0 * h_);
  // Grid over the domain grown by the support (+ 2 nodes for the spline stencil), cut to the
  // solid's own bounds (grown likewise) if it has any.
  const Eigen::Vector3d grow = Eigen::Vector3d::Constant(h_ + offset + 2 * spacing);
  sdf::Aabb box{domain.lo - grow, domain.hi + grow};
  const sdf::Aabb sb = surface_->bounds();
  if (sb.bounded()) {
    box.lo = box.lo.cwiseMax(sb.lo - grow);
    box.hi = box.hi.cwiseMin(sb.hi + grow);
  }
  grid_ = GridSpline::covering(box, spacing);
  const Eigen::Index n = grid_.size();
  psi_.assign(static_cast<std::size_t>(n), 0.0);

  // The shared fine lattice (header): node (i, j, k) sits at fine point m (i, j, k) + kHalf, and its
  // ball point with lattice coordinates l at m (i, j, k) + kHalf + l, at origin + delta (fine - kHalf).
  constexpr int kHalf = 8;
  const double delta = h_ / kHalf;
  const double ratio = spacing / delta;
  const int m = static_cast<int>(std::lround(ratio));
  const Eigen::Vector3i fine_dims = (grid_.dims.array() - 1) * m + 2 * kHalf + 1;
  const double fine_count = static_cast<double>(fine_dims.x()) * fine_dims.y() * fine_dims.z();
  shared_ = quadrature == Quadrature::kShared && m >= 1 && std::abs(ratio - m) <= 1e-12 * ratio &&
            fine_count <= static_cast<double>(Eigen::Index(1) << 25);  // 256 MiB
  const Eigen::Index fy = fine_dims.x(), fz = static_cast<Eigen::Index>(fine_dims.x()) * fine_dims.y();

  // Ball lattice: offsets (and their index offsets on the fine lattice) and normalised kernel weights.
  std::vector<Eigen::Vector3d> offs;
  std::vector<Eigen::Index> fine_offset;
  std::vector<double> wts;
  double total = 0.0;
  for (int i = -kHalf; i <= kHalf; ++i)
    for (int j = -kHalf; j <= kHalf; ++j)
      for (int k = -kHalf; k <= kHalf; ++k) {
        const Eigen::Vector3d s = delta * Eigen::Vector3d(i, j, k);
        const double w = kernel.w(s.norm());
        if (w <= 0.0) continue;
        offs.push_back(s);
        fine_offset.push_back(i + j * fy + k * fz);
        wts.push_back(w);
        total += w;
      }
  for (double& w : wts) w /= total;
  const double band = h_ + 2.0 * spacing;
  const sdf::Sdf& f = *surface_;
  const PlaneIntegral plane(kernel);

  // Per fine point: 1 where clamp(1/2 - F / delta, 0, 1) is surely 0, 2 where it is surely 1 (beyond
  // the ramp by a margin of 1e-4 delta), 0 where F must be evaluated at the ball point itself.
  // A surface that prefers batches (a neural SDF) is evaluated in slabs of points through its
  // batched methods, and the integrals read F at undecided ball points from the fine lattice's
  // values; analytic surfaces keep the point-at-a-time path (the same maps bit for bit as before).
  const bool batched = f.prefers_batches();
  std::vector<std::uint8_t> fine;
  std::vector<double> fine_value;  // F - offset at every fine point (batched surfaces only)
  if (shared_) {
    const double saturated = 0.5 * delta + 1e-4 * delta;
    const auto flag = [&](double value) -> std::uint8_t { return value >= saturated ? 1 : (value <= -saturated ? 2 : 0); };
    if (batched) {
      fine_value = tabulate_on_lattice<double>(f, grid_.origin, delta, kHalf, fine_dims, [&](double F) { return F - offset; });
      fine.resize(fine_value.size());
      for (std::size_t at = 0; at < fine.size(); ++at) fine[at] = flag(fine_value[at]);
    } else {
      fine = tabulate_on_lattice<std::uint8_t>(f, grid_.origin, delta, kHalf, fine_dims, [&](double F) { return flag(F - offset); });
    }
  }
  // Batched surfaces: F and grad F at every node at once.
  Eigen::VectorXd node_F;
  sdf::Points node_grad;
  if (batched) {
    sdf::Points nodes(n, 3);
    for (Eigen::Index idx = 0; idx < n; ++idx) nodes.row(idx) = grid_.node(idx).transpose();
    f.values_and_gradients(nodes, node_F, node_grad);
  }
  int integrated = 0;
  long long evaluations = 0;
#pragma omp parallel for schedule(dynamic, 64) reduction(+ : integrated, evaluations)
  for (Eigen::Index idx = 0; idx < n; ++idx) {
    const Eigen::Vector3i c = grid_.index(idx);
    const int i = c.x(), j = c.y(), k = c.z();
    const Eigen::Vector3d x = grid_.node(idx);
    sdf::Jet3 J;
    if (batched) {
      J.a = node_F[idx];
      for (int a = 0; a < 3; ++a) J.v[a] = node_grad(idx, a);
    } else {
      sdf::Vec3<sdf::Jet3> q;
      for (int a = 0; a < 3; ++a) q(a) = sdf::Jet3(x(a), a);
      J = f.eval(q, -1);
    }
    const double phi = J.a - offset;
    double& out = psi_[static_cast<std::size_t>(idx)];
    if (phi >= band) continue;
    if (phi <= -band) {
      out = 1.0;
      continue;
    }
    Eigen::Vector3d nrm(J.v[0], J.v[1], J.v[2]);
    const double len = nrm.norm();
    nrm = len > 0 ? Eigen::Vector3d(nrm / len) : Eigen::Vector3d::UnitZ();
    const Eigen::Index centre = (m * i + kHalf) + (m * j + kHalf) * fy + (m * k + kHalf) * fz;
    // Exact tangent-plane value plus the quadrature's difference between the solid and that plane
    // (the lattice error is the same in both terms and cancels for locally flat walls).
    double sum = plane.psi(phi);
    for (std::size_t s = 0; s < offs.size(); ++s) {
      const std::uint8_t decided = shared_ ? fine[static_cast<std::size_t>(centre + fine_offset[s])] : 0;
      double solid;  // clamp(1/2 - F(y) / delta, 0, 1)
      if (decided != 0) {
        solid = decided == 1 ? 0.0 : 1.0;
      } else if (!fine_value.empty()) {
        solid = std::clamp(0.5 - fine_value[static_cast<std::size_t>(centre + fine_offset[s])] / delta, 0.0, 1.0);
      } else {
        const Eigen::Vector3d y = x + offs[s];
        const double fs = f.eval(sdf::Vec3<double>(y.x(), y.y(), y.z()), -1) - offset;
        solid = std::clamp(0.5 - fs / delta, 0.0, 1.0);
        ++evaluations;
      }
      sum += wts[s] * (solid - std::clamp(0.5 - (phi + nrm.dot(offs[s])) / delta, 0.0, 1.0));
    }
    out = std::clamp(sum, 0.0, 1.0);
    ++integrated;
  }
  evaluations_ = evaluations;
  integrated_ = integrated;
}

bool VolumeMap::sample(const Eigen::Vector3d& x, Sample& s) const {
  double value;
  Eigen::Vector3d grad;
  bool any = false;
  if (!grid_.eval(psi_, x, value, &grad, &any) || !any) return false;
  s.psi = value;
  s.grad_psi = grad;
  return true;
}

std::shared_ptr<const VolumeMap> cached_volume_map(const sdf::SdfPtr& surface, const sdf::Aabb& domain,
                                                   const CubicKernel& kernel, double spacing, double offset) {
  const std::string key = boundary_map_key("integral", *surface, domain, {kernel.support(), spacing, offset});
  return std::static_pointer_cast<const VolumeMap>(
      cached_boundary_map(key, [&] { return std::make_shared<const VolumeMap>(surface, domain, kernel, spacing, offset); }));
}

}  // namespace surfsup::sph
