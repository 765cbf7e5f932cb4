#include "sph/dfsph.h"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "core/error.h"
#include "sdf/primitives.h"
#include "sph/sample_volume_map.h"

namespace surfsup::sph {
namespace {
// A particle with fewer fluid and boundary neighbours than this is sparse (spray, films): the
// divergence solve leaves it alone and the warm start skips it.
constexpr int kSparseNeighbours = 20;
}  // namespace

const char* to_string(RunStatus s) {
  switch (s) {
    case RunStatus::kOk: return "ok";
    case RunStatus::kNonFinite: return "non_finite";
    case RunStatus::kTimeStepTooSmall: return "time_step_too_small";
  }
  return "?";
}

const char* to_string(BoundaryModel m) {
  switch (m) {
    case BoundaryModel::kIntegral: return "integral";
    case BoundaryModel::kSample: return "sample";
  }
  return "?";
}

std::optional<BoundaryModel> boundary_model_from_string(std::string_view name) {
  for (BoundaryModel m : {BoundaryModel::kIntegral, BoundaryModel::kSample})
    if (name == to_string(m)) return m;
  return std::nullopt;
}

void SolverSettings::validate() const {
  auto positive = [](const char* name, double v) {
    if (!(v > 0.0) || !std::isfinite(v)) fail("solver setting {} = {} must be positive and finite", name, v);
  };
  positive("particle_radius", particle_radius);
  positive("rest_density", rest_density);
  positive("frame_dt", frame_dt);
  positive("cfl", cfl);
  positive("min_dt", min_dt);
  positive("max_density_error", max_density_error);
  positive("max_divergence_error", max_divergence_error);
  if (cfl > 1.0) fail("solver setting cfl = {} must be at most 1", cfl);
  if (min_dt >= frame_dt) fail("solver setting min_dt = {} must be below frame_dt = {}", min_dt, frame_dt);
  if (min_iterations < 0 || max_iterations < std::max(1, min_iterations))
    fail("solver iterations: need 0 <= min ({}) <= max ({}), max >= 1", min_iterations, max_iterations);
  if (min_divergence_iterations < 0 || max_divergence_iterations < std::max(1, min_divergence_iterations))
    fail("divergence iterations: need 0 <= min ({}) <= max ({}), max >= 1", min_divergence_iterations,
         max_divergence_iterations);
  if (!(xsph >= 0.0 && xsph <= 1.0)) fail("solver setting xsph = {} must be in [0, 1]", xsph);
  if (!gravity.allFinite()) fail("solver setting gravity must be finite");
  if (!(map_spacing >= 0.0) || !std::isfinite(map_spacing)) fail("solver setting map_spacing = {} must be >= 0", map_spacing);
  if (!(artificial_viscosity >= 0.0 && artificial_viscosity <= 100.0))
    fail("solver setting artificial_viscosity = {} must be in [0, 100] m/s", artificial_viscosity);
  if (!(boundary_support >= 1.0 && boundary_support <= 4.0))
    fail("solver setting boundary_support = {} must be in [1, 4] particle radii", boundary_support);
  // The grown solid must stay within twice the boundary kernel's support (VolumeMap), the push-out
  // target inside it.
  if (!(boundary_offset >= 0.0 && boundary_offset < 2.0 * boundary_support))
    fail("solver setting boundary_offset = {} must be in [0, 2 boundary_support = {}) particle radii", boundary_offset,
         2.0 * boundary_support);
  if (!(push_out_standoff >= 0.0 && push_out_standoff <= boundary_offset + 1e-12))
    fail("solver setting push_out_standoff = {} must be in [0, boundary_offset = {}] particle radii", push_out_standoff,
         boundary_offset);
}

double block_particle_count(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, double r) {
  const double d = 2.0 * r;
  double n = 1;
  for (int k = 0; k < 3; ++k) {
    const double ext = hi(k) - lo(k);
    if (!(ext >= d)) return 0;
    n *= std::max(1.0, std::round(ext / d) - 1);
  }
  return n;
}

Positions block_particles(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, double r) {
  const double d = 2.0 * r;
  // Refuses a lattice whose size does not fit an index (before any int arithmetic on it).
  if (const double count = block_particle_count(lo, hi, r); count > 2e9)
    fail("fluid block [{}, {}] - [{}, {}] holds {:.3g} particles of radius {} m (at most 2e9)", lo.x(), lo.y(), hi.x(),
         hi.y(), count, r);
  Eigen::Vector3i n;
  for (int k = 0; k < 3; ++k) {
    const double ext = hi(k) - lo(k);
    if (!(ext >= d)) fail("fluid block [{}, {}] along axis {} is smaller than a particle diameter {}", lo(k), hi(k), k, d);
    n(k) = std::max(1, static_cast<int>(std::lround(ext / d)) - 1);
  }
  Positions x(static_cast<Eigen::Index>(n.x()) * n.y() * n.z(), 3);
  Eigen::Vector3d start;
  for (int k = 0; k < 3; ++k) start(k) = 0.5 * (lo(k) + hi(k)) - 0.5 * d * (n(k) - 1);
  Eigen::Index idx = 0;
  for (int k = 0; k < n.z(); ++k)
    for (int j = 0; j < n.y(); ++j)
      for (int i = 0; i < n.x(); ++i) x.row(idx++) = (start + d * Eigen::Vector3d(i, j, k)).transpose();
  return x;
}

Solver::Solver(const SolverSettings& settings, const sdf::Aabb& container, std::vector<sdf::SdfPtr> surfaces,
               Positions x0, Positions v0)
    : settings_(settings), kernel_(settings.support()), container_(container),
      search_(settings.support()), x_(std::move(x0)), v_(std::move(v0)) {
  settings_.validate();
  if (!container.bounded() || !((container.hi - container.lo).array() > 2.0 * settings_.support()).all())
    fail("container [{}, {}, {}] - [{}, {}, {}] must be bounded and wider than two kernel supports ({} m)",
         container.lo.x(), container.lo.y(), container.lo.z(), container.hi.x(), container.hi.y(), container.hi.z(),
         2.0 * settings_.support());
  if (x_.rows() != v_.rows()) fail("solver: {} positions but {} velocities", x_.rows(), v_.rows());
  if (!x_.allFinite() || !v_.allFinite()) fail("solver: non-finite initial positions or velocities");
  for (Eigen::Index i = 0; i < x_.rows(); ++i)
    if ((x_.row(i).transpose().array() < container.lo.array()).any() || (x_.row(i).transpose().array() > container.hi.array()).any())
      fail("solver: particle {} at ({}, {}, {}) is outside the container", i, x_(i, 0), x_(i, 1), x_(i, 2));
  const double spacing = settings_.map_spacing > 0.0 ? settings_.map_spacing : settings_.particle_radius;
  const CubicKernel bkernel(settings_.boundary_support * settings_.particle_radius);
  surfaces.insert(surfaces.begin(), std::make_shared<sdf::Container>(container.lo, container.hi));
  for (auto& s : surfaces) {
    if (!s) fail("solver: null surface");
    if (settings_.boundary_model == BoundaryModel::kSample)
      maps_.push_back(cached_sample_volume_map(s, container, settings_.particle_radius, spacing));
    else
      maps_.push_back(cached_volume_map(s, container, bkernel, spacing, settings_.boundary_offset * settings_.particle_radius));
  }
  // Every particle starts on or outside every grown solid (1e-9 m of rounding allowed).
  const double grown = settings_.boundary_offset * settings_.particle_radius;
  for (std::size_t b = 0; b < maps_.size(); ++b)
    for (Eigen::Index i = 0; i < x_.rows(); ++i) {
      const double F = maps_[b]->surface().eval(sdf::Vec3<double>(x_(i, 0), x_(i, 1), x_(i, 2)), -1);
      if (F < grown - 1e-9)
        fail("solver: particle {} starts at ({}, {}, {}), {} m from {}; particle centres must start at least the "
             "boundary standoff {} m ({} particle radii) off every solid",
             i, x_(i, 0), x_(i, 1), x_(i, 2), F, b == 0 ? std::string("the container walls") : fmt::format("surface {}", b), grown,
             settings_.boundary_offset);
    }
  const std::size_t n = static_cast<std::size_t>(x_.rows());
  cv_acc_.assign(n, 0.0);
  cp_acc_.assign(n, 0.0);
}

void Solver::prepare() {
  const int n = num_particles();
  search_.update(x_);
  const auto& off = search_.offsets();
  const auto& idx = search_.indices();
  const std::size_t pairs = idx.size();
  pair_w_.resize(pairs);
  pair_grad_.resize(3 * pairs);
  bnd_w_.assign(static_cast<std::size_t>(n), 0.0);
  bnd_grad_.assign(3 * static_cast<std::size_t>(n), 0.0);
  bnd_count_.assign(static_cast<std::size_t>(n), 0);
  rho_.resize(static_cast<std::size_t>(n));
  alpha_.resize(static_cast<std::size_t>(n));
  const double V = settings_.particle_volume();
#pragma omp parallel for schedule(static)
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d xi = x_.row(i).transpose();
    double sum_w = kernel_.w_zero();
    Eigen::Vector3d g = Eigen::Vector3d::Zero();
    double sum_g2 = 0.0;
    for (std::int64_t p = off[i]; p < off[i + 1]; ++p) {
      const int j = idx[static_cast<std::size_t>(p)];
      const Eigen::Vector3d d = xi - x_.row(j).transpose();
      const double r = d.norm();
      const double w = kernel_.w(r);
      const Eigen::Vector3d gw = r > 0.0 ? Eigen::Vector3d((kernel_.dw(r) / r) * d) : Eigen::Vector3d::Zero();
      pair_w_[static_cast<std::size_t>(p)] = w;
      for (int k = 0; k < 3; ++k) pair_grad_[3 * static_cast<std::size_t>(p) + k] = gw(k);
      sum_w += w;
      g += V * gw;
      sum_g2 += V * V * gw.squaredNorm();
    }
    double bw = 0.0;
    Eigen::Vector3d bg = Eigen::Vector3d::Zero();
    int bc = 0;
    for (const auto& map : maps_) {
      BoundarySample s;
      if (!map->sample(xi, s)) continue;
      bw += s.psi;
      bg += s.grad_psi;
      ++bc;
    }
    bnd_w_[static_cast<std::size_t>(i)] = bw;
    for (int k = 0; k < 3; ++k) bnd_grad_[3 * static_cast<std::size_t>(i) + k] = bg(k);
    bnd_count_[static_cast<std::size_t>(i)] = bc;
    rho_[static_cast<std::size_t>(i)] = V * sum_w + bw;
    g += bg;
    const double denom = g.squaredNorm() + sum_g2;
    alpha_[static_cast<std::size_t>(i)] = denom > 1e-9 ? 1.0 / denom : 0.0;
  }
  prepared_ = true;
}

// out_i = d(rho_i / rho0)/dt = sum_j V (v_i - v_j) . grad W_ij + v_i . sum_b V_b grad W_ib.
void Solver::compute_density_change(std::vector<double>& out) const {
  const int n = num_particles();
  const auto& off = search_.offsets();
  const auto& idx = search_.indices();
  const double V = settings_.particle_volume();
  out.resize(static_cast<std::size_t>(n));
  const double* v = v_.data();
#pragma omp parallel for schedule(static)
  for (int i = 0; i < n; ++i) {
    const double* vi = v + 3 * i;
    double s = 0.0;
    for (std::int64_t p = off[i]; p < off[i + 1]; ++p) {
      const double* vj = v + 3 * idx[static_cast<std::size_t>(p)];
      const double* g = &pair_grad_[3 * static_cast<std::size_t>(p)];
      s += (vi[0] - vj[0]) * g[0] + (vi[1] - vj[1]) * g[1] + (vi[2] - vj[2]) * g[2];
    }
    const double* bg = &bnd_grad_[3 * static_cast<std::size_t>(i)];
    out[static_cast<std::size_t>(i)] = V * s + vi[0] * bg[0] + vi[1] * bg[1] + vi[2] * bg[2];
  }
}

void Solver::apply_stiffness(const std::vector<double>& c) {
  const int n = num_particles();
  const auto& off = search_.offsets();
  const auto& idx = search_.indices();
  const double V = settings_.particle_volume();
  double* v = v_.data();
#pragma omp parallel for schedule(static)
  for (int i = 0; i < n; ++i) {
    const double ci = c[static_cast<std::size_t>(i)];
    double a0 = 0, a1 = 0, a2 = 0;
    for (std::int64_t p = off[i]; p < off[i + 1]; ++p) {
      const double cij = ci + c[static_cast<std::size_t>(idx[static_cast<std::size_t>(p)])];
      if (cij == 0.0) continue;
      const double* g = &pair_grad_[3 * static_cast<std::size_t>(p)];
      a0 += cij * g[0];
      a1 += cij * g[1];
      a2 += cij * g[2];
    }
    const double* bg = &bnd_grad_[3 * static_cast<std::size_t>(i)];
    v[3 * i] -= V * a0 + ci * bg[0];
    v[3 * i + 1] -= V * a1 + ci * bg[1];
    v[3 * i + 2] -= V * a2 + ci * bg[2];
  }
}

void Solver::warm_start(double dt, std::vector<double>& acc) {
  const std::size_t N = static_cast<std::size_t>(num_particles());
  const double scale = last_dt_ > 0.0 ? dt / last_dt_ : 0.0;
  if (!settings_.warm_start || scale <= 0.0) {
    acc.assign(N, 0.0);
    return;
  }
  c_.resize(N);
  for (std::size_t i = 0; i < N; ++i) {
    const bool sparse = search_.count(static_cast<int>(i)) + bnd_count_[i] < kSparseNeighbours;
    c_[i] = sparse ? 0.0 : 0.5 * scale * acc[i];
  }
  apply_stiffness(c_);
  acc = c_;
}

int Solver::divergence_solve(double dt) {
  const int n = num_particles();
  const std::size_t N = static_cast<std::size_t>(n);
  auto clamp_adv = [&] {
    for (std::size_t i = 0; i < N; ++i) {
      const bool sparse = search_.count(static_cast<int>(i)) + bnd_count_[i] < kSparseNeighbours;
      adv_[i] = sparse ? 0.0 : std::max(adv_[i], 0.0);
    }
  };
  warm_start(dt, cv_acc_);
  compute_density_change(adv_);
  clamp_adv();
  int it = 0;
  while (it < settings_.max_divergence_iterations) {
    double err = 0.0;
    for (std::size_t i = 0; i < N; ++i) err += adv_[i];
    err = n > 0 ? err * dt / n : 0.0;
    if (it >= settings_.min_divergence_iterations && err <= settings_.max_divergence_error) break;
    c_.resize(N);
    for (std::size_t i = 0; i < N; ++i) {
      c_[i] = adv_[i] * alpha_[i];
      cv_acc_[i] += c_[i];
    }
    apply_stiffness(c_);
    compute_density_change(adv_);
    clamp_adv();
    ++it;
  }
  return it;
}

int Solver::pressure_solve(double dt) {
  const int n = num_particles();
  const std::size_t N = static_cast<std::size_t>(n);
  warm_start(dt, cp_acc_);
  // tmp_ = predicted compression max(rho* - 1, 0) with rho* = rho + dt d(rho)/dt.
  auto predict = [&] {
    compute_density_change(adv_);
    tmp_.resize(N);
    for (std::size_t i = 0; i < N; ++i) tmp_[i] = std::max(rho_[i] + dt * adv_[i] - 1.0, 0.0);
  };
  predict();
  int it = 0;
  while (it < settings_.max_iterations) {
    double err = 0.0;
    for (std::size_t i = 0; i < N; ++i) err += tmp_[i];
    err = n > 0 ? err / n : 0.0;
    if (it >= settings_.min_iterations && err <= settings_.max_density_error) break;
    c_.resize(N);
    for (std::size_t i = 0; i < N; ++i) {
      c_[i] = tmp_[i] * alpha_[i] / dt;
      cp_acc_[i] += c_[i];
    }
    apply_stiffness(c_);
    predict();
    ++it;
  }
  return it;
}

int Solver::push_out() {
  const int n = num_particles();
  const double r = settings_.particle_radius;
  const double standoff = settings_.push_out_standoff * r;
  std::vector<int> pushed(static_cast<std::size_t>(n), 0);
#pragma omp parallel for schedule(static)
  for (int i = 0; i < n; ++i) {
    for (const auto& map : maps_) {
      Eigen::Vector3d xi = x_.row(i).transpose();
      const sdf::Sdf& f = map->surface();
      for (int rep = 0; rep < 4; ++rep) {
        const double F = f.eval(sdf::Vec3<double>(xi.x(), xi.y(), xi.z()), -1);
        if (F >= standoff) break;
        sdf::Vec3<sdf::Jet3> q;
        for (int k = 0; k < 3; ++k) q(k) = sdf::Jet3(xi(k), k);
        const sdf::Jet3 J = f.eval(q, -1);
        Eigen::Vector3d nrm(J.v[0], J.v[1], J.v[2]);
        const double len = nrm.norm();
        if (!(len > 0.0)) break;
        nrm /= len;
        xi += (standoff - F) * nrm;
        const double vn = v_.row(i).dot(nrm.transpose());
        if (vn < 0.0) v_.row(i) -= vn * nrm.transpose();
        ++pushed[static_cast<std::size_t>(i)];
      }
      x_.row(i) = xi.transpose();
    }
  }
  int total = 0;
  for (int p : pushed) total += p;
  return total;
}

double Solver::cfl_dt() const {
  double vmax = 0.0;
  for (Eigen::Index i = 0; i < v_.rows(); ++i) vmax = std::max(vmax, v_.row(i).norm());
  vmax += settings_.gravity.norm() * (last_dt_ > 0.0 ? last_dt_ : settings_.frame_dt);
  double dt = std::min(settings_.frame_dt, settings_.cfl * 2.0 * settings_.particle_radius / std::max(vmax, 1e-9));
  // Explicit viscosity is stable for dt <= 0.125 d^2 / nu (Morris et al. 1997, d the particle spacing 2r).
  if (settings_.artificial_viscosity > 0.0) {
    const double d = 2.0 * settings_.particle_radius;
    dt = std::min(dt, 0.125 * d * d / settings_.kinematic_viscosity());
  }
  return dt;
}

void Solver::step(double dt) {
  if (!prepared_) prepare();
  if (settings_.divergence_solver) frame_divergence_iterations_ += divergence_solve(dt);
  // Non-pressure forces: gravity, XSPH and the standard viscosity, in one pass over the pairs:
  //   dv_i = dt g + xsph sum_j (V / rho_j) W_ij v_ji + dt 10 nu sum_j (V / rho_j) (v_ij . x_ij) / (|x_ij|^2 + 0.01 h^2) grad W_ij.
  const int n = num_particles();
  const auto& off = search_.offsets();
  const auto& idx = search_.indices();
  const double V = settings_.particle_volume();
  const double xsph = settings_.xsph, visc = dt * 10.0 * settings_.kinematic_viscosity();
  const double eps2 = 0.01 * settings_.support() * settings_.support();
  const double* xp = x_.data();
  const double* vp = v_.data();
  Positions dv(n, 3);
#pragma omp parallel for schedule(static)
  for (int i = 0; i < n; ++i) {
    const double* xi = xp + 3 * i;
    const double* vi = vp + 3 * i;
    double a[3] = {0, 0, 0}, b[3] = {0, 0, 0};
    for (std::int64_t p = off[i]; p < off[i + 1]; ++p) {
      const std::size_t q = static_cast<std::size_t>(p);
      const int j = idx[q];
      const double* xj = xp + 3 * j;
      const double* vj = vp + 3 * j;
      const double vr = V / rho_[static_cast<std::size_t>(j)];
      const double vij[3] = {vi[0] - vj[0], vi[1] - vj[1], vi[2] - vj[2]};
      const double xij[3] = {xi[0] - xj[0], xi[1] - xj[1], xi[2] - xj[2]};
      const double w = vr * pair_w_[q];
      const double c = vr * (vij[0] * xij[0] + vij[1] * xij[1] + vij[2] * xij[2]) /
                       (xij[0] * xij[0] + xij[1] * xij[1] + xij[2] * xij[2] + eps2);
      const double* g = &pair_grad_[3 * q];
      for (int k = 0; k < 3; ++k) {
        a[k] -= w * vij[k];
        b[k] += c * g[k];
      }
    }
    for (int k = 0; k < 3; ++k) dv(i, k) = xsph * a[k] + visc * b[k] + dt * settings_.gravity(k);
  }
  v_ += dv;
  frame_pressure_iterations_ += pressure_solve(dt);
  x_ += dt * v_;
  frame_pushed_ += push_out();
  last_dt_ = dt;
  ++total_steps_;
  prepared_ = false;
  if (!x_.allFinite() || !v_.allFinite()) status_ = RunStatus::kNonFinite;
}

FrameDiagnostics Solver::step_frame() {
  FrameDiagnostics d;
  d.frame = frame_;
  d.time = time();
  d.status = status_;
  if (status_ != RunStatus::kOk) return d;
  frame_pressure_iterations_ = frame_divergence_iterations_ = frame_pushed_ = 0;
  double remaining = settings_.frame_dt;
  while (status_ == RunStatus::kOk) {
    const double dt_cfl = cfl_dt();
    if (dt_cfl < settings_.min_dt) {
      status_ = RunStatus::kTimeStepTooSmall;
      break;
    }
    const double steps_left = std::ceil(remaining / dt_cfl * (1.0 - 1e-12));
    const bool last = steps_left <= 1.0;
    const double dt = last ? remaining : remaining / steps_left;
    step(dt);
    ++d.steps;
    if (last) break;
    remaining -= dt;
  }
  if (status_ == RunStatus::kOk) {
    ++frame_;
    prepare();
  }
  d.frame = frame_;
  d.time = time();
  d.status = status_;
  d.pressure_iterations = frame_pressure_iterations_;
  d.divergence_iterations = frame_divergence_iterations_;
  d.pushed_out = frame_pushed_;
  if (status_ == RunStatus::kOk) {
    double sum = 0.0, mx = 0.0;
    for (double r : rho_) {
      const double e = std::max(r - 1.0, 0.0);
      sum += e;
      mx = std::max(mx, e);
    }
    d.avg_density_error = rho_.empty() ? 0.0 : sum / static_cast<double>(rho_.size());
    d.max_density_error = mx;
    for (Eigen::Index i = 0; i < v_.rows(); ++i) d.max_speed = std::max(d.max_speed, v_.row(i).norm());
  }
  return d;
}

double Solver::min_sdf(std::size_t b) const {
  if (b >= maps_.size()) fail("solver: boundary {} of {}", b, maps_.size());
  const sdf::Sdf& f = maps_[b]->surface();
  double m = std::numeric_limits<double>::infinity();
  for (Eigen::Index i = 0; i < x_.rows(); ++i)
    m = std::min(m, f.eval(sdf::Vec3<double>(x_(i, 0), x_(i, 1), x_(i, 2)), -1));
  return m;
}

}  // namespace surfsup::sph
