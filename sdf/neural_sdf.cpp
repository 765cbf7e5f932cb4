#include "sdf/neural_sdf.h"

#include <algorithm>
#include <cmath>
#include <random>

#include <fmt/format.h>

#include "core/error.h"
#include "io/hdf5.h"

namespace surfsup::sdf {

void SirenNetwork::check() const {
  if (W.size() < 2) fail("neural SDF: {} layers (need at least one hidden layer and the output layer)", W.size());
  if (b.size() != W.size()) fail("neural SDF: {} weight matrices but {} bias vectors", W.size(), b.size());
  if (!(first_omega > 0) || !(hidden_omega > 0) || !std::isfinite(first_omega) || !std::isfinite(hidden_omega))
    fail("neural SDF: first_omega = {} and hidden_omega = {} must be positive", first_omega, hidden_omega);
  if (!(scale > 0) || !std::isfinite(scale)) fail("neural SDF: scale = {} must be positive", scale);
  if (!centre.allFinite()) fail("neural SDF: centre is not finite");
  const Eigen::Index w = W[0].rows();
  if (w < 1) fail("neural SDF: width {} (need at least 1)", w);
  for (std::size_t l = 0; l < W.size(); ++l) {
    const bool out = l + 1 == W.size();
    const Eigen::Index rows = out ? 1 : w, cols = l == 0 ? 3 : w;
    if (W[l].rows() != rows || W[l].cols() != cols)
      fail("neural SDF: layer_{} W is {} x {}, expected {} x {}", l + 1, W[l].rows(), W[l].cols(), rows, cols);
    if (b[l].size() != rows) fail("neural SDF: layer_{} b has {} entries, expected {}", l + 1, b[l].size(), rows);
    if (!W[l].allFinite() || !b[l].allFinite()) fail("neural SDF: layer_{} holds a non-finite weight", l + 1);
  }
}

SirenNetwork SirenNetwork::random(int width, int depth, std::uint64_t seed, double first_omega, double hidden_omega) {
  if (width < 1 || depth < 1) fail("neural SDF: width {} and depth {} must be at least 1", width, depth);
  SirenNetwork n;
  n.first_omega = first_omega;
  n.hidden_omega = hidden_omega;
  std::mt19937_64 rng(seed);
  const auto uniform = [&](Eigen::Index r, Eigen::Index c, double a) {
    std::uniform_real_distribution<double> u(-a, a);
    Eigen::MatrixXd m(r, c);
    for (Eigen::Index j = 0; j < c; ++j)
      for (Eigen::Index i = 0; i < r; ++i) m(i, j) = u(rng);
    return m;
  };
  for (int l = 0; l <= depth; ++l) {
    const Eigen::Index fan_in = l == 0 ? 3 : width, rows = l == depth ? 1 : width;
    const double a = l == 0 ? 1.0 / 3.0 : std::sqrt(6.0 / width) / hidden_omega;
    n.W.push_back(uniform(rows, fan_in, a));
    n.b.push_back(uniform(rows, 1, 1.0 / std::sqrt(static_cast<double>(fan_in))).col(0));
  }
  n.check();
  return n;
}

NeuralSdf::NeuralSdf(SirenNetwork net, std::string file) : net_(std::move(net)), file_(std::move(file)) {
  net_.check();
  for (std::size_t l = 0; l < net_.W.size(); ++l) {
    Wf_.push_back(net_.W[l].cast<float>());
    bf_.push_back(net_.b[l].cast<float>());
  }
}

void NeuralSdf::write_to(io::H5File& f) const {
  f.set_attr("width", net_.width());
  f.set_attr("depth", net_.depth());
  f.set_attr("first_omega", net_.first_omega);
  f.set_attr("hidden_omega", net_.hidden_omega);
  f.set_attr("scale", net_.scale);
  f.set_attr("centre", std::vector<double>{net_.centre[0], net_.centre[1], net_.centre[2]});
  f.set_attr("source", net_.source);
  f.set_attr("units", std::string("metres; x = (p - centre) / scale, F = scale * f(x)"));
  if (net_.solid.bounded()) {
    f.set_attr("solid_min", std::vector<double>{net_.solid.lo[0], net_.solid.lo[1], net_.solid.lo[2]});
    f.set_attr("solid_max", std::vector<double>{net_.solid.hi[0], net_.solid.hi[1], net_.solid.hi[2]});
  }
  for (std::size_t l = 0; l < net_.W.size(); ++l) {
    io::Group g = f.create_group(fmt::format("layer_{}", l + 1));
    g.write("W", net_.W[l]);
    g.write("b", net_.b[l]);
  }
}

void NeuralSdf::save(const std::filesystem::path& path) {
  io::H5File f = io::H5File::create(path, kSchema, kSchemaVersion);
  write_to(f);
  f.commit();
  file_ = path.string();
}

SirenNetwork NeuralSdf::read_from(const io::H5File& f) {
  SirenNetwork n;
  const int width = f.get_attr<int>("width"), depth = f.get_attr<int>("depth");
  if (width < 1 || depth < 1 || width > 4096 || depth > 64)
    fail("width {} and depth {} must be in 1..4096 and 1..64", width, depth);
  n.first_omega = f.get_attr<double>("first_omega");
  n.hidden_omega = f.get_attr<double>("hidden_omega");
  n.scale = f.get_attr<double>("scale");
  const std::vector<double> c = f.get_attr<std::vector<double>>("centre");
  if (c.size() != 3) fail("attribute centre has {} entries, expected 3", c.size());
  n.centre = Eigen::Vector3d(c[0], c[1], c[2]);
  n.source = f.has_attr("source") ? f.get_attr<std::string>("source") : std::string();
  if (f.has_attr("solid_min") && f.has_attr("solid_max")) {
    const std::vector<double> lo = f.get_attr<std::vector<double>>("solid_min"), hi = f.get_attr<std::vector<double>>("solid_max");
    if (lo.size() != 3 || hi.size() != 3) fail("attributes solid_min and solid_max need 3 entries each");
    n.solid = {Eigen::Vector3d(lo[0], lo[1], lo[2]), Eigen::Vector3d(hi[0], hi[1], hi[2])};
    if (!n.solid.bounded() || !((n.solid.hi - n.solid.lo).array() >= 0).all()) fail("solid_min / solid_max is not a box");
  }
  for (int l = 1; l <= depth + 1; ++l) {
    const io::Group g = f.group(fmt::format("layer_{}", l));
    n.W.push_back(g.read<Eigen::MatrixXd>("W"));
    n.b.push_back(g.read<Eigen::VectorXd>("b"));
  }
  if (n.width() != width) fail("attribute width {} but layer_1 has {} rows", width, n.width());
  return n;
}

std::shared_ptr<NeuralSdf> NeuralSdf::load(const std::filesystem::path& path) {
  const io::H5File f = io::H5File::open(path, kSchema, kSchemaVersion);
  try {
    return std::make_shared<NeuralSdf>(read_from(f), path.string());
  } catch (const std::exception& e) {
    rethrow_with_context(f.where(), e);
  }
}

toml::table NeuralSdf::to_toml() const {
  if (file_.empty()) fail("neural SDF: save the network to a file first (NeuralSdf::save); its TOML form refers to the file");
  toml::table t;
  t.insert("type", "neural");
  if (!name().empty()) t.insert("name", name());
  t.insert("file", file_);
  return t;
}

Aabb NeuralSdf::bounds() const {
  if (net_.solid.bounded()) return net_.solid;
  return {net_.centre.array() - net_.scale, net_.centre.array() + net_.scale};
}

namespace {

constexpr Eigen::Index kBlock = 256;  // points per GEMM block

// One block of points through the network in scalar S: f, its x-gradient (3 tangents) and, with
// a direction v (n x 3, in x units), the directional derivative of the x-gradient along v.
template <class S>
struct Kernel {
  using Mat = Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic>;
  using Vec = Eigen::Matrix<S, Eigen::Dynamic, 1>;
  const std::vector<Mat>& W;
  const std::vector<Vec>& b;
  double first_omega, hidden_omega;

  // x: n x 3. Outputs f (n), g (n x 3: df/dx) and, if v, dg (n x 3: (d^2 f/dx^2) v).
  void run(const Mat& x, const Mat* v, Vec& f, Mat& g, Mat* dg) const {
    const Eigen::Index n = x.rows();
    const int depth = static_cast<int>(W.size()) - 1;
    Mat h = x, dh;                // activations and their derivative along v
    std::array<Mat, 3> t, dt;     // tangents d h / d x_a and their derivative along v
    for (int a = 0; a < 3; ++a) t[static_cast<std::size_t>(a)] = Mat::Zero(n, 3);
    for (int a = 0; a < 3; ++a) t[static_cast<std::size_t>(a)].col(a).setOnes();
    if (v) {
      dh = *v;
      for (auto& m : dt) m = Mat::Zero(n, 3);
    }
    for (int l = 0; l < depth; ++l) {
      const Mat& Wl = W[static_cast<std::size_t>(l)];
      const S omega = static_cast<S>(l == 0 ? first_omega : hidden_omega);
      Mat A = (h * Wl.transpose()).rowwise() + b[static_cast<std::size_t>(l)].transpose();
      A *= omega;
      const Mat s = A.array().sin().matrix(), c = A.array().cos().matrix();
      Mat dA;
      if (v) dA = omega * (dh * Wl.transpose());
      for (int a = 0; a < 3; ++a) {
        auto& ta = t[static_cast<std::size_t>(a)];
        const Mat dZ = omega * (ta * Wl.transpose());  // d A / d x_a
        if (v) {
          auto& da = dt[static_cast<std::size_t>(a)];
          const Mat ddZ = omega * (da * Wl.transpose());
          da = (c.array() * ddZ.array() - s.array() * dA.array() * dZ.array()).matrix();
        }
        ta = (c.array() * dZ.array()).matrix();
      }
      if (v) dh = (c.array() * dA.array()).matrix();
      h = s;
    }
    const Mat& Wo = W.back();
    f = h * Wo.row(0).transpose();
    f.array() += b.back()[0];
    g.resize(n, 3);
    for (int a = 0; a < 3; ++a) g.col(a) = t[static_cast<std::size_t>(a)] * Wo.row(0).transpose();
    if (v) {
      dg->resize(n, 3);
      for (int a = 0; a < 3; ++a) dg->col(a) = dt[static_cast<std::size_t>(a)] * Wo.row(0).transpose();
    }
  }
};

template <class S>
void run_blocks(const SirenNetwork& net, const std::vector<Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic>>& W,
                const std::vector<Eigen::Matrix<S, Eigen::Dynamic, 1>>& b, const Points& p, const Points* u,
                Eigen::VectorXd& F, Points* grad, Points* Hu) {
  using Mat = Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic>;
  using Vec = Eigen::Matrix<S, Eigen::Dynamic, 1>;
  const Kernel<S> kernel{W, b, net.first_omega, net.hidden_omega};
  const Eigen::Index n = p.rows();
  const Eigen::Index blocks = (n + kBlock - 1) / kBlock;
  const Eigen::Array3d lo = net.centre.array() - net.scale, hi = net.centre.array() + net.scale;
  const double inv_s = 1.0 / net.scale;
#pragma omp parallel for schedule(dynamic, 1) if (blocks > 1)
  for (Eigen::Index k = 0; k < blocks; ++k) {
    const Eigen::Index r0 = k * kBlock, m = std::min(kBlock, n - r0);
    Mat x(m, 3), v;
    Points d(m, 3);  // p - clamp(p, B)
    Eigen::Array<bool, Eigen::Dynamic, 3> inside(m, 3);
    for (Eigen::Index i = 0; i < m; ++i)
      for (int a = 0; a < 3; ++a) {
        const double pa = p(r0 + i, a), q = std::clamp(pa, lo[a], hi[a]);
        d(i, a) = pa - q;
        inside(i, a) = pa >= lo[a] && pa <= hi[a];
        x(i, a) = static_cast<S>((q - net.centre[a]) * inv_s);
      }
    if (u) {
      v.resize(m, 3);
      for (Eigen::Index i = 0; i < m; ++i)
        for (int a = 0; a < 3; ++a) v(i, a) = inside(i, a) ? static_cast<S>((*u)(r0 + i, a) * inv_s) : S(0);
    }
    Vec f;
    Mat g, dg;
    kernel.run(x, u ? &v : nullptr, f, g, u ? &dg : nullptr);
    for (Eigen::Index i = 0; i < m; ++i) {
      const double r = d.row(i).norm();
      F[r0 + i] = net.scale * static_cast<double>(f[i]) + r;
      if (grad)
        for (int a = 0; a < 3; ++a)
          (*grad)(r0 + i, a) = (inside(i, a) ? static_cast<double>(g(i, a)) : 0.0) + (r > 0 ? d(i, a) / r : 0.0);
      if (Hu) {
        // grad F = P g(q) + d / r: its derivative along u is P (H_q P u) + (C u - n (n . u)) / r,
        // P the axes inside the box, C the clamped ones, n = d / r (d is zero along P).
        const Eigen::Vector3d ui = u->row(r0 + i).transpose();
        const Eigen::Vector3d nrm = r > 0 ? Eigen::Vector3d(d.row(i).transpose() / r) : Eigen::Vector3d::Zero();
        for (int a = 0; a < 3; ++a) {
          double h = inside(i, a) ? static_cast<double>(dg(i, a)) : 0.0;  // v = P u / scale: dg is H_p u
          if (r > 0) h += ((inside(i, a) ? 0.0 : ui[a]) - nrm[a] * nrm.dot(ui)) / r;
          (*Hu)(r0 + i, a) = h;
        }
      }
    }
  }
}

}  // namespace

void NeuralSdf::batched(const Points& p, const Points* u, Eigen::VectorXd& F, Points* grad, Points* Hu) const {
  F.resize(p.rows());
  if (grad) grad->resize(p.rows(), 3);
  if (Hu) Hu->resize(p.rows(), 3);
  if (float_kernels_) run_blocks<float>(net_, Wf_, bf_, p, u, F, grad, Hu);
  else run_blocks<double>(net_, net_.W, net_.b, p, u, F, grad, Hu);
}

void NeuralSdf::values(const Points& p, Eigen::VectorXd& F) const { batched(p, nullptr, F, nullptr, nullptr); }

void NeuralSdf::values_and_gradients(const Points& p, Eigen::VectorXd& F, Points& grad) const {
  batched(p, nullptr, F, &grad, nullptr);
}

void NeuralSdf::hessian_times(const Points& p, const Points& u, Points& Hu) const {
  if (u.rows() != p.rows()) fail("neural SDF hessian_times: {} points but {} directions", p.rows(), u.rows());
  Eigen::VectorXd F;
  batched(p, &u, F, nullptr, &Hu);
}

void NeuralSdf::vjp(const Points& p, const Eigen::VectorXd& dL_dF, const Points& dL_dgrad, Points* dL_dp,
                    Eigen::VectorXd* dL_dtheta, const std::vector<int>& which) const {
  if (!which.empty()) fail("neural SDF vjp: the network has no design parameters (which has {} entries)", which.size());
  if (dL_dF.size() != p.rows() || dL_dgrad.rows() != p.rows())
    fail("neural SDF vjp: {} points, {} dL_dF and {} dL_dgrad rows", p.rows(), dL_dF.size(), dL_dgrad.rows());
  if (dL_dtheta && dL_dtheta->size() != 0) fail("neural SDF vjp: dL_dtheta has {} entries, expected 0", dL_dtheta->size());
  if (!dL_dp) return;
  if (dL_dp->rows() != p.rows()) fail("neural SDF vjp: dL_dp has {} rows, expected {}", dL_dp->rows(), p.rows());
  Eigen::VectorXd F;
  Points grad, Hv;
  // H is symmetric: H dL_dgrad; without dL_dgrad, F's gradient alone (no Hessian product).
  const bool second_order = !is_zero(dL_dgrad);
  batched(p, second_order ? &dL_dgrad : nullptr, F, &grad, second_order ? &Hv : nullptr);
  dL_dp->array() += grad.array().colwise() * dL_dF.array();
  if (second_order) *dL_dp += Hv;
}

SURFSUP_SDF_INSTANTIATE(NeuralSdf);

}  // namespace surfsup::sdf
