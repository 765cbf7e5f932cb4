#include "sdf/siren_fit.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <random>

#include <fmt/format.h>

#include "core/error.h"
#include "io/hdf5.h"
#include "sdf/mesh_distance.h"
#include "sdf/signed_samples.h"
#include "sdf/surface_sampling.h"

namespace surfsup::sdf {
namespace {

template <class S>
using Mat = Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic>;
template <class S>
using Vec = Eigen::Matrix<S, Eigen::Dynamic, 1>;

struct Shape {
  int width = 0, depth = 0;
  double first_omega = 30, hidden_omega = 30;
  Eigen::Index rows(int l) const { return l == depth ? 1 : width; }
  Eigen::Index cols(int l) const { return l == 0 ? 3 : width; }
  Eigen::Index size() const {
    Eigen::Index n = 0;
    for (int l = 0; l <= depth; ++l) n += rows(l) * cols(l) + rows(l);
    return n;
  }
};

struct Weights {
  double sdf, surface, normal, eikonal;
};

// The means' normalisers: 1 / the batch's distance, surface and total point counts (a chunk of a
// batch uses the whole batch's, so that the chunks' losses and gradients add up to the batch's).
struct Counts {
  double inv_dist, inv_surf, inv_all;
  static Counts of(Eigen::Index n_dist, Eigen::Index n_surf) {
    return {n_dist > 0 ? 1.0 / static_cast<double>(n_dist) : 0.0, n_surf > 0 ? 1.0 / static_cast<double>(n_surf) : 0.0,
            1.0 / static_cast<double>(std::max<Eigen::Index>(1, n_dist + n_surf))};
  }
};

// Buffers of one loss evaluation, kept between steps so that a step allocates nothing once the
// batch size is known (matrices are reassigned at the same size; Eigen then reuses their storage).
template <class S>
struct LossWorkspace {
  struct Cache {  // per hidden layer: its input h and input tangents, sin, cos and tangent pre-activations
    Mat<S> h_in, s, c;
    std::array<Mat<S>, 3> t_in, q;
  };
  std::vector<Cache> cache;
  Mat<S> h, A, g, dg, Gh, dc, dA, ddq;
  std::array<Mat<S>, 3> t, Gt, dq;
  Vec<S> f, df;
  // Inputs of a chunk (SirenFitter::step).
  Mat<S> X, normals;
  Vec<S> target, grad;
};

// The fit's loss over points X = [distance points; surface points] (x units) and its gradient
// with respect to the flat parameters (see SirenFitter::loss_and_gradient; overwritten), by
// reverse-over-forward: the forward pass carries h and the three tangents dh/dx_a per layer.
template <class S>
double siren_loss(const Shape& sh, const S* theta, const Mat<S>& X, Eigen::Index n_dist, const Vec<S>& target,
                  const Mat<S>& normals, const Weights& w, const Counts& counts, S* grad, LossWorkspace<S>& ws) {
  const Eigen::Index n = X.rows();
  const int D = sh.depth;
  std::vector<Eigen::Map<const Mat<S>>> W;
  std::vector<Eigen::Map<const Vec<S>>> b;
  {
    const S* at = theta;
    for (int l = 0; l <= D; ++l) {
      W.emplace_back(at, sh.rows(l), sh.cols(l));
      at += sh.rows(l) * sh.cols(l);
      b.emplace_back(at, sh.rows(l));
      at += sh.rows(l);
    }
  }
  ws.cache.resize(static_cast<std::size_t>(D));
  Mat<S>& h = ws.h;
  auto& t = ws.t;
  h = X;
  for (int a = 0; a < 3; ++a) {
    t[static_cast<std::size_t>(a)].setZero(n, 3);
    t[static_cast<std::size_t>(a)].col(a).setOnes();
  }
  for (int l = 0; l < D; ++l) {
    auto& k = ws.cache[static_cast<std::size_t>(l)];
    const auto& Wl = W[static_cast<std::size_t>(l)];
    const S omega = static_cast<S>(l == 0 ? sh.first_omega : sh.hidden_omega);
    ws.A.noalias() = h * Wl.transpose();
    ws.A.rowwise() += b[static_cast<std::size_t>(l)].transpose();
    ws.A *= omega;
    k.h_in = h;
    k.s = ws.A.array().sin().matrix();
    k.c = ws.A.array().cos().matrix();
    for (int a = 0; a < 3; ++a) {
      const auto ua = static_cast<std::size_t>(a);
      k.q[ua].noalias() = omega * (t[ua] * Wl.transpose());
      k.t_in[ua] = t[ua];
      t[ua] = (k.c.array() * k.q[ua].array()).matrix();
    }
    h = k.s;
  }
  const auto wo = W[static_cast<std::size_t>(D)].row(0).transpose();
  Vec<S>& f = ws.f;
  Mat<S>& g = ws.g;
  f.noalias() = h * wo;
  f.array() += b[static_cast<std::size_t>(D)][0];
  g.resize(n, 3);
  for (int a = 0; a < 3; ++a) g.col(a).noalias() = t[static_cast<std::size_t>(a)] * wo;

  // Loss and its derivatives with respect to f and g per point.
  double loss = 0;
  Vec<S>& df = ws.df;
  Mat<S>& dg = ws.dg;
  df.setZero(n);
  dg.setZero(n, 3);
  const double inv_d = counts.inv_dist, inv_s = counts.inv_surf, inv_n = counts.inv_all;
  for (Eigen::Index i = 0; i < n; ++i) {
    const double gn = static_cast<double>(g.row(i).norm());
    if (i < n_dist) {
      const double e = static_cast<double>(f[i] - target[i]);
      loss += w.sdf * inv_d * std::abs(e);
      df[i] += static_cast<S>(w.sdf * inv_d * (e > 0 ? 1.0 : e < 0 ? -1.0 : 0.0));
    } else {
      const Eigen::Index j = i - n_dist;
      const double fi = static_cast<double>(f[i]);
      loss += w.surface * inv_s * std::abs(fi);
      df[i] += static_cast<S>(w.surface * inv_s * (fi > 0 ? 1.0 : fi < 0 ? -1.0 : 0.0));
      if (gn > 0) {
        const double cosang = static_cast<double>(g.row(i).dot(normals.row(j))) / gn;
        loss += w.normal * inv_s * (1.0 - cosang);
        // d(-g.n/|g|)/dg = -(n - (g.n) g / |g|^2) / |g|
        for (int a = 0; a < 3; ++a)
          dg(i, a) += static_cast<S>(-w.normal * inv_s *
                                     (static_cast<double>(normals(j, a)) - cosang * static_cast<double>(g(i, a)) / gn) / gn);
      }
    }
    loss += w.eikonal * inv_n * (gn - 1) * (gn - 1);
    if (gn > 0)
      for (int a = 0; a < 3; ++a) dg(i, a) += static_cast<S>(w.eikonal * inv_n * 2 * (gn - 1) * static_cast<double>(g(i, a)) / gn);
  }
  if (!grad) return loss;

  // Backward.
  std::vector<Eigen::Map<Mat<S>>> gW;
  std::vector<Eigen::Map<Vec<S>>> gb;
  {
    S* at = grad;
    for (int l = 0; l <= D; ++l) {
      gW.emplace_back(at, sh.rows(l), sh.cols(l));
      at += sh.rows(l) * sh.cols(l);
      gb.emplace_back(at, sh.rows(l));
      at += sh.rows(l);
    }
  }
  for (auto& m : gW) m.setZero();
  for (auto& v : gb) v.setZero();
  // Output layer: f = h wo + bo, g_a = t_a wo.
  gW[static_cast<std::size_t>(D)].row(0).noalias() = (h.transpose() * df).transpose();
  for (int a = 0; a < 3; ++a)
    gW[static_cast<std::size_t>(D)].row(0).noalias() += (t[static_cast<std::size_t>(a)].transpose() * dg.col(a)).transpose();
  gb[static_cast<std::size_t>(D)][0] = df.sum();
  Mat<S>& Gh = ws.Gh;
  auto& Gt = ws.Gt;
  Gh.noalias() = df * wo.transpose();
  for (int a = 0; a < 3; ++a) Gt[static_cast<std::size_t>(a)].noalias() = dg.col(a) * wo.transpose();
  for (int l = D - 1; l >= 0; --l) {
    const auto& k = ws.cache[static_cast<std::size_t>(l)];
    const auto& Wl = W[static_cast<std::size_t>(l)];
    const S omega = static_cast<S>(l == 0 ? sh.first_omega : sh.hidden_omega);
    // t_out_a = c . q_a: dL/dc = sum_a Gt_a . q_a, dL/dq_a = Gt_a . c; h_out = s.
    ws.dc.setZero(n, sh.width);
    for (int a = 0; a < 3; ++a) {
      const auto ua = static_cast<std::size_t>(a);
      ws.dc.array() += Gt[ua].array() * k.q[ua].array();
      ws.dq[ua] = (Gt[ua].array() * k.c.array()).matrix();
    }
    ws.dA = (Gh.array() * k.c.array() - ws.dc.array() * k.s.array()).matrix();
    // A = omega (h_in W^T + b); q_a = omega t_in_a W^T.
    gW[static_cast<std::size_t>(l)].noalias() += omega * (ws.dA.transpose() * k.h_in);
    gb[static_cast<std::size_t>(l)].noalias() += omega * ws.dA.colwise().sum().transpose();
    for (int a = 0; a < 3; ++a)
      gW[static_cast<std::size_t>(l)].noalias() += omega * (ws.dq[static_cast<std::size_t>(a)].transpose() * k.t_in[static_cast<std::size_t>(a)]);
    if (l > 0) {
      Gh.noalias() = omega * (ws.dA * Wl);
      for (int a = 0; a < 3; ++a) Gt[static_cast<std::size_t>(a)].noalias() = omega * (ws.dq[static_cast<std::size_t>(a)] * Wl);
    }
  }
  return loss;
}

// Slices of a step's batch evaluated in parallel (SirenFitter::step).
constexpr int kChunks = 4;
using ChunkWorkspaces = std::array<LossWorkspace<float>, kChunks>;

Shape shape_of(const SirenFitSettings& s) { return {s.width, s.depth, s.first_omega, s.hidden_omega}; }

std::uint64_t mix(std::uint64_t seed, std::uint64_t k) { return mix_seed(seed, k); }

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  const auto k = static_cast<std::size_t>(q * static_cast<double>(v.size() - 1));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

// Every setting that shapes the fit, as text (stored with a fit's state; a resume must match it).
std::string settings_text(const SirenFitSettings& s) {
  return fmt::format("width={} depth={} omegas={},{} steps={} batch={} samples={},{},{} sigma={} padding={} "
                     "weights={},{},{},{} lr={},{},{} seed={}",
                     s.width, s.depth, s.first_omega, s.hidden_omega, s.steps, s.batch, s.surface_samples, s.near_samples,
                     s.volume_samples, s.near_sigma, s.padding, s.w_sdf, s.w_surface, s.w_normal, s.w_eikonal, s.lr_initial,
                     s.lr_final, s.lr_decay, s.seed);
}

}  // namespace

void SirenFitSettings::validate() const {
  if (width < 1 || width > 1024) fail("fit-sdf: width {} must be in 1..1024", width);
  if (depth < 1 || depth > 16) fail("fit-sdf: depth {} must be in 1..16", depth);
  if (!(first_omega > 0) || !(hidden_omega > 0)) fail("fit-sdf: the omegas must be positive");
  if (steps < 0) fail("fit-sdf: steps {} must be >= 0", steps);
  if (batch < 8) fail("fit-sdf: batch {} must be at least 8", batch);
  if (surface_samples < 1 || near_samples < 2 || volume_samples < 1) fail("fit-sdf: every sample pool needs points");
  if (!(near_sigma > 0)) fail("fit-sdf: near_sigma {} must be positive", near_sigma);
  if (!(padding >= 0)) fail("fit-sdf: padding {} must be >= 0", padding);
  if (!(lr_initial > 0) || !(lr_final >= 0) || lr_final > lr_initial) fail("fit-sdf: need 0 <= lr_final <= lr_initial, lr_initial > 0");
}

SirenFitter::SirenFitter(const io::TriangleMesh& mesh, const SirenFitSettings& settings, std::string source)
    : settings_(settings), source_(std::move(source)), mesh_(mesh),
      adam_({settings.lr_initial, settings.lr_final, settings.lr_decay, std::max(1.0, static_cast<double>(settings.steps))},
            shape_of(settings).size()) {
  settings_.validate();
  workspace_ = std::shared_ptr<void>(new ChunkWorkspaces(), [](void* p) { delete static_cast<ChunkWorkspaces*>(p); });
  distance_ = std::make_shared<const MeshDistance>(mesh_, false);
  const MeshDistance& md = *distance_;
  closed_ = md.closed();
  const Eigen::Vector3d lo = mesh_.vertices.colwise().minCoeff().transpose(), hi = mesh_.vertices.colwise().maxCoeff().transpose();
  centre_ = 0.5 * (lo + hi);
  scale_ = 0.5 * (hi - lo).maxCoeff() * (1.0 + settings_.padding);
  if (!(scale_ > 0)) fail("fit-sdf: the mesh has no extent");
  const SurfaceSamples s = sample_surface_with_normals(mesh_, settings_.surface_samples, mix(settings_.seed, 1));
  surf_p_ = s.points;
  surf_n_ = s.normals;
  const Points near_base = sample_surface(mesh_, settings_.near_samples, mix(settings_.seed, 2));
  const Points near = jitter(near_base, settings_.near_sigma, 10 * settings_.near_sigma, mix(settings_.seed, 3));
  const Points vol = uniform_box(settings_.volume_samples, centre_.array() - scale_, centre_.array() + scale_, mix(settings_.seed, 4));
  near_count_ = static_cast<int>(near.rows());
  dist_p_.resize(near.rows() + vol.rows(), 3);
  dist_p_ << near, vol;
  dist_d_ = signed_distances(md, dist_p_);
  const SirenNetwork init = SirenNetwork::random(settings_.width, settings_.depth, mix(settings_.seed, 5), settings_.first_omega,
                                                 settings_.hidden_omega);
  params_.resize(shape_of(settings_).size());
  Eigen::Index at = 0;
  for (int l = 0; l <= settings_.depth; ++l) {
    const Eigen::MatrixXf Wf = init.W[static_cast<std::size_t>(l)].cast<float>();
    params_.segment(at, Wf.size()) = Eigen::Map<const Eigen::VectorXf>(Wf.data(), Wf.size());
    at += Wf.size();
    params_.segment(at, init.b[static_cast<std::size_t>(l)].size()) = init.b[static_cast<std::size_t>(l)].cast<float>();
    at += init.b[static_cast<std::size_t>(l)].size();
  }
}

Eigen::VectorXd SirenFitter::flat_params() const { return params_.cast<double>(); }

double SirenFitter::loss_and_gradient(const Eigen::VectorXd& params, const Points& near_p, const Eigen::VectorXd& near_d,
                                      const Points& surf_p, const Points& surf_n, Eigen::VectorXd* grad) const {
  const Eigen::Index nd = near_p.rows(), ns = surf_p.rows();
  Mat<double> X(nd + ns, 3);
  for (Eigen::Index i = 0; i < nd; ++i) X.row(i) = (near_p.row(i) - centre_.transpose()) / scale_;
  for (Eigen::Index i = 0; i < ns; ++i) X.row(nd + i) = (surf_p.row(i) - centre_.transpose()) / scale_;
  const Vec<double> target = near_d / scale_;
  const Mat<double> normals = surf_n;
  if (grad) grad->resize(params.size());
  const Weights w{settings_.w_sdf, settings_.w_surface, settings_.w_normal, settings_.w_eikonal};
  LossWorkspace<double> ws;
  return siren_loss<double>(shape_of(settings_), params.data(), X, nd, target, normals, w, Counts::of(nd, ns),
                            grad ? grad->data() : nullptr, ws);
}

double SirenFitter::step() {
  // The batch of this step: half distance points (near and volume by their shares), a quarter
  // more volume, a quarter surface points; drawn by (seed, step).
  std::mt19937_64 rng(mix(settings_.seed, 1000 + static_cast<std::uint64_t>(adam_.steps())));
  const int nb = settings_.batch, n_surf = nb / 4, n_vol = nb / 4, n_near = nb - n_surf - n_vol;
  std::uniform_int_distribution<Eigen::Index> pick_near(0, near_count_ - 1), pick_vol(near_count_, dist_p_.rows() - 1),
      pick_surf(0, surf_p_.rows() - 1);
  Mat<float> X(nb, 3), normals(n_surf, 3);
  Vec<float> target(n_near + n_vol);
  const auto put = [&](Eigen::Index row, const Eigen::RowVector3d& p) { X.row(row) = ((p - centre_.transpose()) / scale_).cast<float>(); };
  for (int i = 0; i < n_near + n_vol; ++i) {
    const Eigen::Index k = i < n_near ? pick_near(rng) : pick_vol(rng);
    put(i, dist_p_.row(k));
    target[i] = static_cast<float>(dist_d_[k] / scale_);
  }
  for (int i = 0; i < n_surf; ++i) {
    const Eigen::Index k = pick_surf(rng);
    put(n_near + n_vol + i, surf_p_.row(k));
    normals.row(i) = surf_n_.row(k).cast<float>();
  }
  // kChunks fixed slices of the batch (each its share of distance and surface points) run in
  // parallel with single-threaded GEMMs, and their losses and gradients are added in chunk order:
  // one fork per step instead of one per GEMM, and the same sums for any thread count.
  const Weights w{settings_.w_sdf, settings_.w_surface, settings_.w_normal, settings_.w_eikonal};
  const Eigen::Index nd = n_near + n_vol;
  const Counts counts = Counts::of(nd, n_surf);
  auto& chunks = *static_cast<ChunkWorkspaces*>(workspace_.get());
  std::array<double, kChunks> loss{};
#pragma omp parallel for schedule(static)
  for (int c = 0; c < kChunks; ++c) {
    LossWorkspace<float>& ws = chunks[static_cast<std::size_t>(c)];
    const Eigen::Index d0 = nd * c / kChunks, d1 = nd * (c + 1) / kChunks;
    const Eigen::Index s0 = n_surf * c / kChunks, s1 = n_surf * (c + 1) / kChunks;
    ws.X.resize(d1 - d0 + s1 - s0, 3);
    ws.X << X.middleRows(d0, d1 - d0), X.middleRows(nd + s0, s1 - s0);
    ws.target = target.segment(d0, d1 - d0);
    ws.normals = normals.middleRows(s0, s1 - s0);
    ws.grad.resize(params_.size());
    loss[static_cast<std::size_t>(c)] = siren_loss<float>(shape_of(settings_), params_.data(), ws.X, d1 - d0, ws.target,
                                                          ws.normals, w, counts, ws.grad.data(), ws);
  }
  Eigen::VectorXf& g = chunks[0].grad;
  for (int c = 1; c < kChunks; ++c) {
    g += chunks[static_cast<std::size_t>(c)].grad;
    loss[0] += loss[static_cast<std::size_t>(c)];
  }
  adam_.step(params_, g);
  return loss[0];
}

NeuralSdf SirenFitter::network() const {
  // The trained network maps x = (p - centre) / scale to f = F / scale: NeuralSdf's own frame.
  SirenNetwork n;
  n.first_omega = settings_.first_omega;
  n.hidden_omega = settings_.hidden_omega;
  n.centre = centre_;
  n.scale = scale_;
  n.source = source_;
  n.solid = {mesh_.vertices.colwise().minCoeff().transpose(), mesh_.vertices.colwise().maxCoeff().transpose()};
  const Shape sh = shape_of(settings_);
  Eigen::Index at = 0;
  for (int l = 0; l <= sh.depth; ++l) {
    n.W.push_back(Eigen::Map<const Eigen::MatrixXf>(params_.data() + at, sh.rows(l), sh.cols(l)).cast<double>());
    at += sh.rows(l) * sh.cols(l);
    n.b.push_back(params_.segment(at, sh.rows(l)).cast<double>());
    at += sh.rows(l);
  }
  return NeuralSdf(std::move(n));
}

void SirenFitter::save(const std::filesystem::path& path) const {
  io::H5File f = io::H5File::create(path, NeuralSdf::kSchema, NeuralSdf::kSchemaVersion);
  network().write_to(f);
  io::Group st = f.create_group("fit_state");
  st.set_attr("step", static_cast<std::int64_t>(adam_.steps()));
  st.set_attr("settings", settings_text(settings_));
  st.write("params", params_);
  st.write("adam_m", adam_.m());
  st.write("adam_v", adam_.v());
  f.commit();
}

void SirenFitter::resume(const std::filesystem::path& path) {
  const io::H5File f = io::H5File::open(path, NeuralSdf::kSchema, NeuralSdf::kSchemaVersion);
  if (!f.has("fit_state")) fail("{}: no fit_state group (not written by fit-sdf, or already finished and stripped)", f.where());
  const io::Group st = f.group("fit_state");
  const std::string want = settings_text(settings_), have = st.get_attr<std::string>("settings");
  if (have != want) fail("{}: the fit was started with other settings ({}) than these ({}); start afresh", f.where(), have, want);
  const Eigen::VectorXf p = st.read<Eigen::VectorXf>("params");
  if (p.size() != params_.size()) fail("{}: fit_state params has {} values, expected {}", f.where(), p.size(), params_.size());
  adam_.restore(st.get_attr<std::int64_t>("step"), st.read<Eigen::VectorXf>("adam_m"), st.read<Eigen::VectorXf>("adam_v"));
  params_ = p;
}

SirenFitReport SirenFitter::report(int samples, double band) const {
  SirenFitReport r;
  r.band = band;
  r.closed = closed_;
  const MeshDistance& md = *distance_;
  const Points base = sample_surface(mesh_, samples, mix(settings_.seed, 101));
  // Held-out points within the band: uniform offsets along random directions up to `band`.
  std::mt19937_64 rng(mix(settings_.seed, 102));
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Points near(samples, 3);
  for (int i = 0; i < samples; ++i) {
    Eigen::Vector3d d;
    do d = Eigen::Vector3d(u(rng), u(rng), u(rng));
    while (d.squaredNorm() > 1 || d.squaredNorm() < 1e-6);
    near.row(i) = base.row(i) + (band * u(rng)) * d.normalized().transpose();
  }
  const Eigen::VectorXd d = signed_distances(md, near);
  const NeuralSdf net = network();
  Eigen::VectorXd F;
  Points G;
  net.values_and_gradients(near, F, G);
  std::vector<double> err, gerr;
  for (int i = 0; i < samples; ++i) {
    if (std::abs(d[i]) > band) continue;
    err.push_back(std::abs(F[i] - d[i]));
    gerr.push_back(std::abs(G.row(i).norm() - 1.0));
  }
  r.points = static_cast<int>(err.size());
  if (!err.empty()) {
    double s = 0, sg = 0;
    for (std::size_t i = 0; i < err.size(); ++i) {
      s += err[i];
      sg += gerr[i];
    }
    r.mean_abs_error = s / static_cast<double>(err.size());
    r.p95_abs_error = percentile(err, 0.95);
    r.mean_grad_norm_error = sg / static_cast<double>(gerr.size());
    r.max_grad_norm_error = *std::max_element(gerr.begin(), gerr.end());
  }
  const SurfaceSamples s = sample_surface_with_normals(mesh_, samples, mix(settings_.seed, 103));
  net.values_and_gradients(s.points, F, G);
  std::vector<double> ang;
  double sum = 0;
  for (int i = 0; i < samples; ++i) {
    const double c = std::clamp(G.row(i).normalized().dot(s.normals.row(i)), -1.0, 1.0);
    ang.push_back(std::acos(c) * 180.0 / M_PI);
    sum += ang.back();
  }
  r.mean_normal_deg = sum / samples;
  r.p95_normal_deg = percentile(ang, 0.95);
  return r;
}

}  // namespace surfsup::sdf
