#include "sdf/render.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <Eigen/Geometry>

#include "core/error.h"

namespace surfsup::sdf {
namespace {

using V3 = Eigen::Vector3d;

// Spheres on a uniform grid of cell c = 4 radius. distance(p) is exact within one cell and a bound
// (c - radius) beyond, since every sphere outside the 27 cells around p is at least c away.
class SphereCloud {
 public:
  SphereCloud(const Points& centres, double radius) : x_(centres), r_(radius), c_(4.0 * radius) {
    if (x_.rows() == 0) return;
    lo_ = x_.colwise().minCoeff().transpose();
    const Eigen::Vector3d hi = x_.colwise().maxCoeff().transpose();
    for (int k = 0; k < 3; ++k) n_[k] = std::max(1, static_cast<int>((hi(k) - lo_(k)) / c_) + 1);
    start_.assign(static_cast<std::size_t>(n_[0]) * n_[1] * n_[2] + 1, 0);
    std::vector<long> cell(static_cast<std::size_t>(x_.rows()));
    for (Eigen::Index i = 0; i < x_.rows(); ++i) {
      cell[static_cast<std::size_t>(i)] = index(x_.row(i).transpose());
      ++start_[static_cast<std::size_t>(cell[static_cast<std::size_t>(i)]) + 1];
    }
    for (std::size_t k = 1; k < start_.size(); ++k) start_[k] += start_[k - 1];
    order_.resize(static_cast<std::size_t>(x_.rows()));
    std::vector<long> fill(start_.begin(), start_.end() - 1);
    for (Eigen::Index i = 0; i < x_.rows(); ++i) order_[static_cast<std::size_t>(fill[static_cast<std::size_t>(cell[static_cast<std::size_t>(i)])]++)] = static_cast<int>(i);
  }
  bool empty() const { return x_.rows() == 0; }
  // Distance bound to the spheres; `nearest` = index of the closest centre found (or -1).
  double distance(const V3& p, int* nearest = nullptr) const {
    double best = std::numeric_limits<double>::infinity();
    int arg = -1;
    int c[3];
    for (int k = 0; k < 3; ++k) c[k] = static_cast<int>(std::floor((p(k) - lo_(k)) / c_));
    for (int dz = -1; dz <= 1; ++dz)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          const int a = c[0] + dx, b = c[1] + dy, e = c[2] + dz;
          if (a < 0 || b < 0 || e < 0 || a >= n_[0] || b >= n_[1] || e >= n_[2]) continue;
          const long cell = a + static_cast<long>(n_[0]) * (b + static_cast<long>(n_[1]) * e);
          for (long q = start_[static_cast<std::size_t>(cell)]; q < start_[static_cast<std::size_t>(cell) + 1]; ++q) {
            const int i = order_[static_cast<std::size_t>(q)];
            const double d = (p - x_.row(i).transpose()).squaredNorm();
            if (d < best) {
              best = d;
              arg = i;
            }
          }
        }
    if (nearest) *nearest = arg;
    return std::min(std::sqrt(best), c_) - r_;
  }
  V3 centre(int i) const { return x_.row(i).transpose(); }

 private:
  long index(const V3& p) const {
    int c[3];
    for (int k = 0; k < 3; ++k) c[k] = std::clamp(static_cast<int>((p(k) - lo_(k)) / c_), 0, n_[k] - 1);
    return c[0] + static_cast<long>(n_[0]) * (c[1] + static_cast<long>(n_[1]) * c[2]);
  }
  const Points& x_;
  double r_, c_;
  V3 lo_ = V3::Zero();
  int n_[3] = {1, 1, 1};
  std::vector<long> start_;
  std::vector<int> order_;
};

struct Scene {
  const Sdf& sdf;
  const SphereCloud& cloud;
  Aabb box;        // marching region (frame grown a little)
  double floor_z;  // ground height
  double scale;    // size of the framed region (m)
  double eps;      // hit tolerance (m)
  bool ground;
  bool shadows;
};

double F(const Scene& s, const V3& p) {
  const double f = s.sdf.eval(p, -1);
  return s.cloud.empty() ? f : std::min(f, s.cloud.distance(p));
}

V3 normal_at(const Scene& s, const V3& p) {
  Vec3<Jet3> q;
  for (int k = 0; k < 3; ++k) q(k) = Jet3(p(k), k);
  Jet3 r = s.sdf.eval(q, -1);
  V3 n(r.v[0], r.v[1], r.v[2]);
  const double len = n.norm();
  return len > 0 ? V3(n / len) : V3::UnitZ();
}

// Ray/box slab test; returns false if the ray misses.
bool clip(const Aabb& b, const V3& o, const V3& d, double& t0, double& t1) {
  t0 = 0.0;
  t1 = std::numeric_limits<double>::infinity();
  for (int k = 0; k < 3; ++k) {
    const double inv = 1.0 / d(k);
    double a = (b.lo(k) - o(k)) * inv, c = (b.hi(k) - o(k)) * inv;
    if (a > c) std::swap(a, c);
    t0 = std::max(t0, a);
    t1 = std::min(t1, c);
  }
  return t0 <= t1;
}

// First t in [t0, t1] where F < eps, or -1.
double trace(const Scene& s, const V3& o, const V3& d, double t0, double t1) {
  double t = t0;
  for (int i = 0; i < 400 && t <= t1; ++i) {
    const double f = F(s, o + t * d);
    if (f < s.eps) return t;
    t += std::max(f, 0.25 * s.eps);
  }
  return -1.0;
}

// Soft shadow factor in [0, 1] towards the light (1 = fully lit).
double soft_shadow(const Scene& s, const V3& p, const V3& l) {
  double t0, t1;
  if (!clip(s.box, p, l, t0, t1)) return 1.0;
  double res = 1.0, t = std::max(t0, 4 * s.eps);
  for (int i = 0; i < 96 && t < t1; ++i) {
    const double h = F(s, p + t * l);
    if (h < 0.5 * s.eps) return 0.0;
    res = std::min(res, 10.0 * h / t);
    t += std::clamp(h, 0.5 * s.eps, 0.05 * s.scale);
  }
  return std::clamp(res, 0.0, 1.0);
}

double ambient_occlusion(const Scene& s, const V3& p, const V3& n) {
  double occ = 0.0, w = 1.0;
  for (int i = 1; i <= 5; ++i) {
    const double h = 0.03 * s.scale * i;
    occ += w * std::max(0.0, h - F(s, p + h * n));
    w *= 0.6;
  }
  return std::clamp(1.0 - 4.0 * occ / s.scale, 0.0, 1.0);
}

V3 shade(const Scene& s, const V3& o, const V3& d, const V3& base, const V3& water) {
  const V3 light = V3(-0.45, -0.8, 1.0).normalized();
  const V3 sky(0.78, 0.84, 0.92);
  double t0 = 0, t1 = -1;
  double t_hit = clip(s.box, o, d, t0, t1) ? trace(s, o, d, t0, t1) : -1.0;
  const double t_floor = (s.ground && d.z() < 0) ? (s.floor_z - o.z()) / d.z() : -1.0;
  if (t_hit > 0 && (t_floor < 0 || t_hit < t_floor)) {
    const V3 p = o + t_hit * d;
    int near = -1;
    const bool on_particle = !s.cloud.empty() && s.cloud.distance(p, &near) < s.sdf.eval(p, -1) && near >= 0;
    const V3 n = on_particle ? V3((p - s.cloud.centre(near)).normalized()) : normal_at(s, p);
    const V3& albedo = on_particle ? water : base;
    const double diff = std::max(0.0, n.dot(light));
    const double sh = s.shadows ? soft_shadow(s, p + 2 * s.eps * n, light) : 1.0;
    const double ao = s.shadows ? ambient_occlusion(s, p, n) : 1.0;
    const double spec = std::pow(std::max(0.0, (light - d).normalized().dot(n)), 40.0) * sh;
    const double sky_light = 0.5 + 0.5 * n.z();
    V3 c = albedo.cwiseProduct(V3::Constant(1.1 * diff * sh) + 0.35 * sky_light * ao * sky) + V3::Constant(0.25 * spec);
    return c;
  }
  if (t_floor > 0) {
    const V3 p = o + t_floor * d;
    const double cell = 0.1;  // 10 cm checks
    const bool odd = (static_cast<long>(std::floor(p.x() / cell)) + static_cast<long>(std::floor(p.y() / cell))) & 1;
    const V3 albedo = odd ? V3(0.62, 0.62, 0.64) : V3(0.74, 0.74, 0.76);
    const double sh = s.shadows ? soft_shadow(s, p + V3(0, 0, s.eps), light) : 1.0;
    const double fade = std::exp(-0.15 * (t_floor / s.scale));
    const V3 c = albedo * (0.35 + 0.65 * sh * light.z());
    return fade * c + (1 - fade) * sky;
  }
  return sky * (0.9 + 0.1 * d.z());
}

std::uint8_t to_byte(double linear) {
  const double g = std::pow(std::clamp(linear, 0.0, 1.0), 1.0 / 2.2);
  return static_cast<std::uint8_t>(std::lround(255.0 * g));
}

}  // namespace

io::Image render(const Sdf& sdf, const RenderOptions& opt) {
  Aabb frame = opt.frame.bounded() ? opt.frame : sdf.bounds();
  if (!frame.bounded())
    fail("render: the surface '{}' is unbounded; give a region to frame (e.g. --bounds)", sdf.type());
  if (opt.width <= 0 || opt.height <= 0) fail("render: image size {}x{} must be positive", opt.width, opt.height);
  const V3 centre = 0.5 * (frame.lo + frame.hi);
  const double radius = std::max(0.5 * (frame.hi - frame.lo).norm(), 1e-6);
  static const Points kNone(0, 3);
  const SphereCloud cloud(opt.particles ? *opt.particles : kNone, opt.particle_radius);
  Scene s{sdf, cloud, frame, frame.lo.z(), 2 * radius, 1e-4 * radius, opt.ground, opt.shadows};
  s.box.lo.array() -= 0.05 * radius;
  s.box.hi.array() += 0.05 * radius;

  const double half_fov = 0.5 * opt.fov_deg * std::numbers::pi / 180.0;
  const V3 back = opt.view_dir.normalized();
  const V3 eye = centre + back * (radius / std::sin(half_fov)) * 1.05;
  const V3 fwd = -back;
  V3 right = fwd.cross(V3::UnitZ());
  if (right.norm() < 1e-9) right = V3::UnitX();
  right.normalize();
  const V3 up = right.cross(fwd);
  const double tan_half = std::tan(half_fov);
  const double aspect = static_cast<double>(opt.width) / opt.height;
  const V3 base(opt.surface_color[0] / 255.0, opt.surface_color[1] / 255.0, opt.surface_color[2] / 255.0);
  const V3 base_linear = base.array().pow(2.2);
  const V3 water_linear =
      V3(opt.particle_color[0] / 255.0, opt.particle_color[1] / 255.0, opt.particle_color[2] / 255.0).array().pow(2.2);

  io::Image img(opt.width, opt.height);
#pragma omp parallel for schedule(dynamic, 4)
  for (int y = 0; y < opt.height; ++y) {
    for (int x = 0; x < opt.width; ++x) {
      V3 acc = V3::Zero();
      // 2x2 supersampling against jagged silhouettes.
      for (int sy = 0; sy < 2; ++sy)
        for (int sx = 0; sx < 2; ++sx) {
          const double u = (2.0 * (x + 0.25 + 0.5 * sx) / opt.width - 1.0) * tan_half * aspect;
          const double v = (1.0 - 2.0 * (y + 0.25 + 0.5 * sy) / opt.height) * tan_half;
          acc += shade(s, eye, (fwd + u * right + v * up).normalized(), base_linear, water_linear);
        }
      acc *= 0.25;
      const std::size_t i = 3 * (static_cast<std::size_t>(y) * opt.width + x);
      img.rgb[i] = to_byte(acc.x());
      img.rgb[i + 1] = to_byte(acc.y());
      img.rgb[i + 2] = to_byte(acc.z());
    }
  }
  return img;
}

}  // namespace surfsup::sdf
