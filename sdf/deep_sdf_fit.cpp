#include "sdf/deep_sdf_fit.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <random>
#include <sstream>

#include <fmt/format.h>

#include "core/error.h"
#include "io/hdf5.h"
#include "sdf/signed_samples.h"

namespace surfsup::sdf {
namespace {

template <class S>
using Mat = Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic>;
template <class S>
using Vec = Eigen::Matrix<S, Eigen::Dynamic, 1>;

// Offsets of the flat parameter vector (see DeepSdfFitter::loss_and_gradient).
struct Layout {
  int width = 0, depth = 0, code_dim = 0, shapes = 0;
  double omega0 = 30, omega = 30;
  std::vector<Eigen::Index> W, b;  // depth + 1 layers
  Eigen::Index Wz = 0, codes = 0, size = 0;

  Layout(const DeepSdfFitSettings& s, int num_shapes)
      : width(s.width), depth(s.depth), code_dim(s.code_dim), shapes(num_shapes), omega0(s.first_omega), omega(s.hidden_omega) {
    Eigen::Index at = 0;
    for (int l = 0; l <= depth; ++l) {
      W.push_back(at);
      at += rows(l) * cols(l);
      b.push_back(at);
      at += rows(l);
    }
    Wz = at;
    at += static_cast<Eigen::Index>(width) * code_dim;
    codes = at;
    at += static_cast<Eigen::Index>(code_dim) * shapes;
    size = at;
  }
  Eigen::Index rows(int l) const { return l == depth ? 1 : width; }
  Eigen::Index cols(int l) const { return l == 0 ? 3 : width; }
};

// The loss terms of one shape's points (X: 3 x n, normalised; t: n targets, normalised) with its
// code; adds the gradient (scaled as the batch's normalisation: 1 / total_points for the L1 term,
// code_reg / total_shapes for the code's) into grad if not null. Returns the same-scaled loss.
template <class S>
S shape_loss(const Layout& lay, const S* p, const Mat<S>& X, int shape, const Vec<S>& t, S delta, S code_reg,
             S total_points, S total_shapes, S* grad) {
  using MapM = Eigen::Map<const Mat<S>>;
  using MapV = Eigen::Map<const Vec<S>>;
  const Eigen::Index n = X.cols();
  const MapV z(p + lay.codes + static_cast<Eigen::Index>(shape) * lay.code_dim, lay.code_dim);
  const MapM Wz(p + lay.Wz, lay.width, lay.code_dim);
  std::vector<Mat<S>> A(static_cast<std::size_t>(lay.depth)), H(static_cast<std::size_t>(lay.depth));
  for (int l = 0; l < lay.depth; ++l) {
    const MapM W(p + lay.W[static_cast<std::size_t>(l)], lay.rows(l), lay.cols(l));
    Vec<S> bias = MapV(p + lay.b[static_cast<std::size_t>(l)], lay.rows(l));
    if (l == 0) bias += Wz * z;
    const S omega = static_cast<S>(l == 0 ? lay.omega0 : lay.omega);
    A[static_cast<std::size_t>(l)] = ((l == 0 ? Mat<S>(W * X) : Mat<S>(W * H[static_cast<std::size_t>(l - 1)])).colwise() + bias) * omega;
    H[static_cast<std::size_t>(l)] = A[static_cast<std::size_t>(l)].array().sin().matrix();
  }
  const MapM Wo(p + lay.W.back(), 1, lay.width);
  const S bo = p[lay.b.back()];
  const Mat<S> f = (Wo * H.back()).array() + bo;  // 1 x n
  S loss = 0;
  Mat<S> df(1, n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const S cf = std::clamp(f(0, i), -delta, delta), ct = std::clamp(t[i], -delta, delta);
    const S r = cf - ct;
    loss += std::abs(r);
    const S sgn = r > 0 ? S(1) : r < 0 ? S(-1) : S(0);
    df(0, i) = std::abs(f(0, i)) < delta ? sgn / total_points : S(0);
  }
  loss /= total_points;
  loss += code_reg / total_shapes * z.squaredNorm();
  if (!grad) return loss;
  using MapMG = Eigen::Map<Mat<S>>;
  using MapVG = Eigen::Map<Vec<S>>;
  MapMG(grad + lay.W.back(), 1, lay.width) += df * H.back().transpose();
  grad[lay.b.back()] += df.sum();
  Mat<S> dH = Wo.transpose() * df;  // width x n
  for (int l = lay.depth - 1; l >= 0; --l) {
    const auto ul = static_cast<std::size_t>(l);
    const S omega = static_cast<S>(l == 0 ? lay.omega0 : lay.omega);
    const Mat<S> dA = (dH.array() * A[ul].array().cos() * omega).matrix();  // d/d(pre-activation before omega)
    MapMG(grad + lay.W[ul], lay.rows(l), lay.cols(l)) += dA * (l == 0 ? X : H[ul - 1]).transpose();
    const Vec<S> db = dA.rowwise().sum();
    MapVG(grad + lay.b[ul], lay.rows(l)) += db;
    if (l == 0) {
      MapMG(grad + lay.Wz, lay.width, lay.code_dim) += db * z.transpose();
      MapVG(grad + lay.codes + static_cast<Eigen::Index>(shape) * lay.code_dim, lay.code_dim) +=
          Wz.transpose() * db + (2 * code_reg / total_shapes) * z;
    } else {
      dH = MapM(p + lay.W[ul], lay.rows(l), lay.cols(l)).transpose() * dA;
    }
  }
  return loss;
}

std::uint64_t mix(std::uint64_t seed, std::uint64_t k) { return mix_seed(seed, k); }

// Column k of X = row i of p in the normalised frame, component by component (Eigen expressions
// that mix a Points row with a Vector3d draw GCC 12's false -Warray-bounds under AVX-512).
template <class S>
void put_normalised(Mat<S>& X, Eigen::Index k, const Points& p, Eigen::Index i, const Eigen::Vector3d& centre, double scale) {
  for (int d = 0; d < 3; ++d) X(d, k) = static_cast<S>((p(i, d) - centre[d]) / scale);
}

}  // namespace

void DeepSdfFitSettings::validate() const {
  if (width < 1 || width > 4096) fail("train-sdf: width = {}: must be in 1..4096", width);
  if (depth < 1 || depth > 32) fail("train-sdf: depth = {}: must be in 1..32", depth);
  if (code_dim < 1 || code_dim > 1024) fail("train-sdf: code_dim = {}: must be in 1..1024", code_dim);
  if (!(first_omega > 0) || !(hidden_omega > 0)) fail("train-sdf: the omegas must be positive");
  if (steps < 0) fail("train-sdf: steps = {}: must be >= 0", steps);
  if (shapes_per_batch < 1) fail("train-sdf: shapes_per_batch = {}: must be >= 1", shapes_per_batch);
  if (points_per_shape < 1) fail("train-sdf: points_per_shape = {}: must be >= 1", points_per_shape);
  if (!(clamp > 0)) fail("train-sdf: clamp = {}: must be positive (m)", clamp);
  if (!(code_reg >= 0)) fail("train-sdf: code_reg = {}: must be >= 0", code_reg);
  if (!(code_init_std >= 0)) fail("train-sdf: code_init_std = {}: must be >= 0", code_init_std);
  if (!(padding >= 0)) fail("train-sdf: padding = {}: must be >= 0", padding);
  if (!(lr_initial > 0) || !(lr_final > 0) || !(lr_decay > 0)) fail("train-sdf: learning rates and decay must be positive");
}

std::string DeepSdfFitSettings::to_string() const {
  return fmt::format(
      "width={} depth={} code_dim={} first_omega={} hidden_omega={} steps={} shapes_per_batch={} points_per_shape={} "
      "clamp={} code_reg={} code_init_std={} padding={} lr=({}, {}, {}) seed={}",
      width, depth, code_dim, first_omega, hidden_omega, steps, shapes_per_batch, points_per_shape, clamp, code_reg,
      code_init_std, padding, lr_initial, lr_final, lr_decay, seed);
}

DeepSdfFitter::DeepSdfFitter(std::vector<ShapeSamples> shapes, const DeepSdfFitSettings& settings, std::string family)
    : settings_(settings),
      family_(std::move(family)),
      shapes_(std::move(shapes)),
      adam_({settings.lr_initial, settings.lr_final, settings.lr_decay, std::max(1.0, static_cast<double>(settings.steps))},
            Layout(settings, static_cast<int>(std::max<std::size_t>(shapes_.size(), 1))).size) {
  settings_.validate();
  if (shapes_.empty()) fail("train-sdf: no shapes to train on");
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = -lo;
  for (const ShapeSamples& s : shapes_) {
    if (s.points.rows() == 0) fail("train-sdf: shape '{}' has no samples", s.name);
    lo = lo.cwiseMin(s.lo);
    hi = hi.cwiseMax(s.hi);
  }
  // The network's box: the cube the samples' domain points were drawn in, so that every point of
  // it is constrained for every shape; samples without domain points: the cube around the shapes.
  const ShapeSamples& first = shapes_.front();
  for (const ShapeSamples& s : shapes_)
    if (s.domain.bounded() != first.domain.bounded() ||
        (s.domain.bounded() && (s.domain.lo != first.domain.lo || s.domain.hi != first.domain.hi)))
      fail("train-sdf: shapes '{}' and '{}' were sampled in different domains; sample them again with one recipe",
           first.name, s.name);
  if (first.domain.bounded()) {
    centre_ = 0.5 * (first.domain.lo + first.domain.hi);
    scale_ = 0.5 * (first.domain.hi - first.domain.lo).maxCoeff();
  } else {
    const FamilyCube cube = family_cube(lo, hi, settings_.padding);
    centre_ = cube.centre;
    scale_ = cube.half;
  }
  if (!(scale_ > 0)) fail("train-sdf: the shapes have no extent");
  const Layout lay(settings_, num_shapes());
  params_.setZero(lay.size);
  const SirenNetwork init = SirenNetwork::random(settings_.width, settings_.depth, mix(settings_.seed, 5),
                                                 settings_.first_omega, settings_.hidden_omega);
  for (int l = 0; l <= settings_.depth; ++l) {
    const auto ul = static_cast<std::size_t>(l);
    const Eigen::MatrixXf W = init.W[ul].cast<float>();
    params_.segment(lay.W[ul], W.size()) = Eigen::Map<const Eigen::VectorXf>(W.data(), W.size());
    params_.segment(lay.b[ul], lay.rows(l)) = init.b[ul].cast<float>();
  }
  // W_z as the first layer's x columns are drawn (SIREN's first layer: U(-1/fan_in, 1/fan_in)
  // for fan_in = 3 + code_dim would shrink x's; codes are small, so W_z starts at the x scale).
  std::mt19937_64 rng(mix(settings_.seed, 6));
  std::uniform_real_distribution<float> u(-1.0f / 3, 1.0f / 3);
  for (Eigen::Index i = 0; i < static_cast<Eigen::Index>(settings_.width) * settings_.code_dim; ++i) params_[lay.Wz + i] = u(rng);
  std::normal_distribution<float> nd(0.0f, static_cast<float>(settings_.code_init_std));
  for (Eigen::Index i = lay.codes; i < lay.size; ++i) params_[i] = nd(rng);
}

double DeepSdfFitter::loss_and_gradient(const Eigen::VectorXd& params, const Points& x, const std::vector<int>& shape,
                                        const Eigen::VectorXd& sdf, Eigen::VectorXd* grad) const {
  const Layout lay(settings_, num_shapes());
  if (params.size() != lay.size) fail("train-sdf: {} parameters, expected {}", params.size(), lay.size);
  if (static_cast<Eigen::Index>(shape.size()) != x.rows() || sdf.size() != x.rows())
    fail("train-sdf: {} points, {} shape indices and {} distances", x.rows(), shape.size(), sdf.size());
  std::map<int, std::vector<Eigen::Index>> by_shape;
  for (Eigen::Index i = 0; i < x.rows(); ++i) {
    const int s = shape[static_cast<std::size_t>(i)];
    if (s < 0 || s >= num_shapes()) fail("train-sdf: shape index {} out of range", s);
    by_shape[s].push_back(i);
  }
  if (grad) grad->setZero(lay.size);
  double loss = 0;
  const double delta = settings_.clamp / scale_;
  for (const auto& [s, rows] : by_shape) {
    Mat<double> X(3, static_cast<Eigen::Index>(rows.size()));
    Vec<double> t(static_cast<Eigen::Index>(rows.size()));
    for (std::size_t k = 0; k < rows.size(); ++k) {
      put_normalised(X, static_cast<Eigen::Index>(k), x, rows[k], centre_, scale_);
      t[static_cast<Eigen::Index>(k)] = sdf[rows[k]] / scale_;
    }
    loss += shape_loss<double>(lay, params.data(), X, s, t, delta, settings_.code_reg, static_cast<double>(x.rows()),
                               static_cast<double>(by_shape.size()), grad ? grad->data() : nullptr);
  }
  return loss;
}

double DeepSdfFitter::step() {
  const Layout lay(settings_, num_shapes());
  std::mt19937_64 rng(mix(settings_.seed, 1000 + static_cast<std::uint64_t>(adam_.steps())));
  // S distinct shapes (all of them if there are fewer), then points_per_shape samples of each.
  std::vector<int> order(static_cast<std::size_t>(num_shapes()));
  for (int i = 0; i < num_shapes(); ++i) order[static_cast<std::size_t>(i)] = i;
  std::shuffle(order.begin(), order.end(), rng);
  const int S = std::min(settings_.shapes_per_batch, num_shapes());
  const int P = settings_.points_per_shape;
  std::vector<Mat<float>> X(static_cast<std::size_t>(S));
  std::vector<Vec<float>> t(static_cast<std::size_t>(S));
  for (int k = 0; k < S; ++k) {
    const ShapeSamples& sh = shapes_[static_cast<std::size_t>(order[static_cast<std::size_t>(k)])];
    std::uniform_int_distribution<Eigen::Index> pick(0, sh.points.rows() - 1);
    X[static_cast<std::size_t>(k)].resize(3, P);
    t[static_cast<std::size_t>(k)].resize(P);
    for (int i = 0; i < P; ++i) {
      const Eigen::Index j = pick(rng);
      put_normalised(X[static_cast<std::size_t>(k)], i, sh.points, j, centre_, scale_);
      t[static_cast<std::size_t>(k)][i] = static_cast<float>(sh.sdf[j] / scale_);
    }
  }
  std::vector<Eigen::VectorXf> grads(static_cast<std::size_t>(S));
  std::vector<float> losses(static_cast<std::size_t>(S));
  const float delta = static_cast<float>(settings_.clamp / scale_);
#pragma omp parallel for schedule(dynamic)
  for (int k = 0; k < S; ++k) {
    const auto uk = static_cast<std::size_t>(k);
    grads[uk].setZero(lay.size);
    losses[uk] = shape_loss<float>(lay, params_.data(), X[uk], order[uk], t[uk], delta,
                                   static_cast<float>(settings_.code_reg), static_cast<float>(S) * static_cast<float>(P),
                                   static_cast<float>(S), grads[uk].data());
  }
  Eigen::VectorXf g = Eigen::VectorXf::Zero(lay.size);
  double loss = 0;
  for (int k = 0; k < S; ++k) {
    g += grads[static_cast<std::size_t>(k)];
    loss += losses[static_cast<std::size_t>(k)];
  }
  adam_.step(params_, g);
  return loss;
}

DeepSdfFamily DeepSdfFitter::family() const {
  const Layout lay(settings_, num_shapes());
  DeepSdfFamily d;
  d.family = family_;
  SirenNetwork& n = d.net;
  n.first_omega = settings_.first_omega;
  n.hidden_omega = settings_.hidden_omega;
  n.centre = centre_;
  n.scale = scale_;
  n.source = family_ + " (DeepSDF family)";
  for (int l = 0; l <= settings_.depth; ++l) {
    const auto ul = static_cast<std::size_t>(l);
    n.W.push_back(Eigen::Map<const Eigen::MatrixXf>(params_.data() + lay.W[ul], lay.rows(l), lay.cols(l)).cast<double>());
    n.b.push_back(Eigen::Map<const Eigen::VectorXf>(params_.data() + lay.b[ul], lay.rows(l)).cast<double>());
  }
  d.Wz = Eigen::Map<const Eigen::MatrixXf>(params_.data() + lay.Wz, lay.width, lay.code_dim).cast<double>();
  d.codes = Eigen::Map<const Eigen::MatrixXf>(params_.data() + lay.codes, lay.code_dim, lay.shapes).transpose().cast<double>();
  for (const ShapeSamples& s : shapes_) d.names.push_back(s.name);
  const double mean = d.codes.mean();
  d.code_sigma = std::sqrt((d.codes.array() - mean).square().mean());
  return d;
}

void DeepSdfFitter::save(const std::filesystem::path& path) const {
  io::H5File f = io::H5File::create(path, DeepSdfFamily::kSchema, DeepSdfFamily::kSchemaVersion);
  family().write_to(f);
  io::Group st = f.create_group("fit_state");
  st.set_attr("settings", settings_.to_string());
  st.set_attr("step", static_cast<std::int64_t>(adam_.steps()));
  st.write("params", params_);
  st.write("adam_m", adam_.m());
  st.write("adam_v", adam_.v());
  if (!curve_.empty()) {
    Eigen::MatrixXd c(static_cast<Eigen::Index>(curve_.size()), 2);
    for (std::size_t i = 0; i < curve_.size(); ++i) c.row(static_cast<Eigen::Index>(i)) << curve_[i][0], curve_[i][1];
    st.write("curve", c);
  }
  f.commit();
}

void DeepSdfFitter::resume(const std::filesystem::path& path) {
  const io::H5File f = io::H5File::open(path, DeepSdfFamily::kSchema, DeepSdfFamily::kSchemaVersion);
  const io::Group st = f.group("fit_state");
  if (st.get_attr<std::string>("settings") != settings_.to_string())
    fail("{}: written with other settings ({}); this run has {}", path.string(), st.get_attr<std::string>("settings"),
         settings_.to_string());
  const std::vector<std::string> names = DeepSdfFamily::load(path).names;
  std::vector<std::string> mine;
  for (const ShapeSamples& s : shapes_) mine.push_back(s.name);
  if (names != mine) fail("{}: trained on other shapes ({} of them); this run has {}", path.string(), names.size(), mine.size());
  const Eigen::VectorXf p = st.read<Eigen::VectorXf>("params");
  if (p.size() != params_.size()) fail("{}: {} parameters, expected {}", path.string(), p.size(), params_.size());
  adam_.restore(st.get_attr<std::int64_t>("step"), st.read<Eigen::VectorXf>("adam_m"), st.read<Eigen::VectorXf>("adam_v"));
  params_ = p;
  curve_.clear();
  if (st.has("curve")) {
    const Eigen::MatrixXd c = st.read<Eigen::MatrixXd>("curve");
    if (c.cols() != 2) fail("{}: fit_state/curve has {} columns, expected 2 (step, loss)", path.string(), c.cols());
    for (Eigen::Index i = 0; i < c.rows(); ++i) curve_.push_back({c(i, 0), c(i, 1)});
  }
}

Eigen::VectorXd reconstruct_code(const DeepSdfFamily& family, const ShapeSamples& samples, int steps, double lr,
                                 int points, double clamp, double code_reg, std::uint64_t seed, double* loss) {
  family.check();
  if (samples.points.rows() == 0) fail("reconstruct: shape '{}' has no samples", samples.name);
  if (steps < 0 || points < 1 || !(lr > 0) || !(clamp > 0)) fail("reconstruct: bad settings");
  DeepSdfFitSettings s;
  s.width = family.net.width();
  s.depth = family.net.depth();
  s.code_dim = family.code_dim();
  s.first_omega = family.net.first_omega;
  s.hidden_omega = family.net.hidden_omega;
  const Layout lay(s, 1);
  Eigen::VectorXd p = Eigen::VectorXd::Zero(lay.size);
  for (int l = 0; l <= s.depth; ++l) {
    const auto ul = static_cast<std::size_t>(l);
    const Eigen::MatrixXd& W = family.net.W[ul];
    p.segment(lay.W[ul], W.size()) = Eigen::Map<const Eigen::VectorXd>(W.data(), W.size());
    p.segment(lay.b[ul], lay.rows(l)) = family.net.b[ul];
  }
  p.segment(lay.Wz, family.Wz.size()) = Eigen::Map<const Eigen::VectorXd>(family.Wz.data(), family.Wz.size());
  const double scale = family.net.scale, delta = clamp / scale;
  const Eigen::Vector3d centre = family.net.centre;
  ad::Adam adam({lr, lr * 0.1, 0.1, std::max(1.0, static_cast<double>(steps))}, lay.code_dim);
  Eigen::VectorXf z = Eigen::VectorXf::Zero(lay.code_dim);
  std::mt19937_64 rng(seed);
  std::uniform_int_distribution<Eigen::Index> pick(0, samples.points.rows() - 1);
  const auto batch_of = [&](const std::vector<Eigen::Index>& rows, Mat<double>& X, Vec<double>& t) {
    X.resize(3, static_cast<Eigen::Index>(rows.size()));
    t.resize(static_cast<Eigen::Index>(rows.size()));
    for (std::size_t k = 0; k < rows.size(); ++k) {
      put_normalised(X, static_cast<Eigen::Index>(k), samples.points, rows[k], centre, scale);
      t[static_cast<Eigen::Index>(k)] = samples.sdf[rows[k]] / scale;
    }
  };
  Eigen::VectorXd g(lay.size);
  Mat<double> X;
  Vec<double> t;
  std::vector<Eigen::Index> rows(static_cast<std::size_t>(points));
  for (int k = 0; k < steps; ++k) {
    for (auto& r : rows) r = pick(rng);
    batch_of(rows, X, t);
    p.segment(lay.codes, lay.code_dim) = z.cast<double>();
    g.setZero();
    shape_loss<double>(lay, p.data(), X, 0, t, delta, code_reg, static_cast<double>(points), 1.0, g.data());
    const Eigen::VectorXf gz = g.segment(lay.codes, lay.code_dim).cast<float>();
    adam.step(z, gz);
  }
  p.segment(lay.codes, lay.code_dim) = z.cast<double>();
  if (loss) {
    std::vector<Eigen::Index> all(static_cast<std::size_t>(samples.points.rows()));
    for (Eigen::Index i = 0; i < samples.points.rows(); ++i) all[static_cast<std::size_t>(i)] = i;
    batch_of(all, X, t);
    *loss = shape_loss<double>(lay, p.data(), X, 0, t, delta, code_reg, static_cast<double>(all.size()), 1.0, nullptr);
  }
  return z.cast<double>();
}

}  // namespace surfsup::sdf
