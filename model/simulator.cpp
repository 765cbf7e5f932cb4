#include "model/simulator.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"

namespace surfsup::model {
namespace {

using Eigen::Index;

// Row loops over particles run on OpenMP threads only above this many rows.
constexpr Index kParallelMinRows = 2048;

}  // namespace

template <class T>
Simulator<T>::Simulator(const Model<T>& model, const sdf::Sdf* surface, const Positions* surface_particles,
                        SimulatorOptions options)
    : model_(&model),
      surface_(surface),
      surface_particles_(surface_particles),
      options_(options),
      baseline_(model.config().features.mode == FeatureMode::kGnsBaseline),
      sdf_sampler_(model.config().features.sdf_gradient_stencil) {
  if (!(options_.projection_skin >= 0) || !std::isfinite(options_.projection_skin)) {
    fail("Simulator: projection_skin = {} must be >= 0 and finite", options_.projection_skin);
  }
  if (baseline_) {
    if (!surface_particles_ || surface_particles_->rows() < 1) {
      fail("Simulator: the GNS baseline needs its surface particles (at least one)");
    }
    if (!surface_particles_->allFinite()) fail("Simulator: a surface particle position is not finite");
  } else if (surface_particles_) {
    fail("Simulator: surface particles given to a {} model (GNS baseline only)", to_string(model.config().features.mode));
  }
}

template <class T>
void Simulator<T>::check_history(std::span<const Positions> history) const {
  const auto h = static_cast<std::size_t>(history_length());
  if (history.size() != h) fail("Simulator: history has {} frames, expected {}", history.size(), h);
  const Index n = history[0].rows();
  if (n < 1) fail("Simulator: no particles");
  for (std::size_t k = 1; k < h; ++k) {
    if (history[k].rows() != n) fail("Simulator: history frame {} has {} rows, frame 0 has {}", k, history[k].rows(), n);
  }
}

template <class T>
std::span<const Positions> Simulator<T>::node_history(std::span<const Positions> history) const {
  return baseline_ ? std::span<const Positions>(node_history_) : history;
}

template <class T>
void Simulator<T>::evaluate(std::span<const Positions> history, ForwardMode mode) {
  check_history(history);
  const FeatureBuilder& features = model_->features();
  const Positions& x = history.back();
  const Index n = x.rows();
  FeatureInputs in;
  if (baseline_) {
    // Nodes: the fluid, then the surface particles within R of it (model/baseline_graph.h).
    baseline_graph_.build(history, *surface_particles_, features.config().radius, graph_, node_history_, types_);
    in.history = node_history_;
    in.types = types_;
  } else {
    if (surface_) {
      sdf_sampler_.sample(*surface_, x, sdf_values_, sdf_gradients_);
    } else {
      sdf_values_.setConstant(n, kNoSurfaceDistance);
      sdf_gradients_.setZero(n, 3);
    }
    in.history = history;
    in.sdf_values = &sdf_values_;
    in.sdf_gradients = &sdf_gradients_;
    graph_builder_.build(x, features.config().radius, graph_);
  }
  const Positions& nodes = in.history.back();
  node_feats_.resize(nodes.rows(), features.node_dim());
  edge_feats_.resize(graph_.num_edges(), features.edge_dim());
  features.forward<T>(in, graph_, node_feats_, edge_feats_);
  out_.resize(nodes.rows(), 3);
  GnnWorkspace<T>& ws = mode == ForwardMode::kTraining ? training_ws_ : inference_ws_;
  model_->gnn().forward(model_->params(), node_feats_, edge_feats_, graph_, ws, out_, mode);
  counts_ = {nodes.rows(), graph_.num_edges()};
}

template <class T>
void Simulator<T>::integrate(std::span<const Positions> history, Positions& next) const {
  const Positions& x = history.back();
  const Positions& x_prev = history[history.size() - 2];
  const Index n = x.rows();
  const Eigen::RowVector3d mean = model_->config().acc_mean.transpose();
  const Eigen::RowVector3d acc_std = model_->config().acc_std.transpose();
  next.resize(n, 3);
#pragma omp parallel for schedule(static) if (n >= kParallelMinRows)
  for (Index i = 0; i < n; ++i) {
    const Eigen::RowVector3d a = out_.row(i).template cast<double>().cwiseProduct(acc_std) + mean;
    next.row(i) = 2 * x.row(i) - x_prev.row(i) + a;
  }
}

template <class T>
void Simulator<T>::step(std::span<const Positions> history, Positions& next) {
  for (const Positions& h : history) {
    if (&h == &next) fail("Simulator::step: next aliases a history frame");
  }
  evaluate(history, ForwardMode::kInference);
  integrate(history, next);
  if (!options_.project || !next.allFinite()) return;
  project_onto_surface(next, nullptr);
  Eigen::RowVector3d lo, hi;
  if (container_box(lo, hi)) {
    for (Index i = 0; i < next.rows(); ++i) next.row(i) = next.row(i).cwiseMax(lo).cwiseMin(hi);
  }
}

template <class T>
void Simulator<T>::project_onto_surface(Positions& p, std::vector<Index>* inside) {
  if (inside) inside->clear();
  if (!surface_) return;
  surface_->values_and_gradients(p, proj_values_, proj_gradients_);
  const Index n = p.rows();
#pragma omp parallel for schedule(static) if (n >= kParallelMinRows)
  for (Index i = 0; i < n; ++i) {
    const double depth = proj_values_[i] - options_.projection_skin;
    if (depth < 0) p.row(i) -= depth * proj_gradients_.row(i);
  }
  if (inside) {
    for (Index i = 0; i < n; ++i) {
      if (proj_values_[i] - options_.projection_skin < 0) inside->push_back(i);
    }
  }
}

template <class T>
bool Simulator<T>::container_box(Eigen::RowVector3d& lo, Eigen::RowVector3d& hi) const {
  const FeatureConfig& f = model_->features().config();
  if (!f.wall_features) return false;
  lo = f.container_lo.transpose().array() + options_.projection_skin;
  hi = f.container_hi.transpose().array() - options_.projection_skin;
  return true;
}

template <class T>
void Simulator<T>::step_vjp(std::span<const Positions> history, const Positions& dL_dnext,
                            std::span<Positions> dL_dhistory, Eigen::VectorXd* dL_dtheta, const std::vector<int>& which,
                            ad::ParamBuffer<T>* dL_dweights) {
  check_history(history);
  const Index n = history.back().rows();
  if (dL_dnext.rows() != n) fail("Simulator::step_vjp: dL_dnext has {} rows, expected {}", dL_dnext.rows(), n);
  if (dL_dhistory.size() != history.size()) {
    fail("Simulator::step_vjp: {} history gradients for {} frames", dL_dhistory.size(), history.size());
  }
  for (const Positions& g : dL_dhistory) {
    if (g.rows() != n) fail("Simulator::step_vjp: a history gradient has {} rows, expected {}", g.rows(), n);
  }
  if (dL_dtheta && surface_) {
    const auto k = which.empty() ? static_cast<std::size_t>(surface_->num_params()) : which.size();
    if (static_cast<std::size_t>(dL_dtheta->size()) != k) {
      fail("Simulator::step_vjp: dL_dtheta has size {}, expected {}", dL_dtheta->size(), k);
    }
  }

  if (dL_dweights && !dL_dweights->same_layout(model_->params())) {
    fail("Simulator::step_vjp: the weight gradient buffer's layout is not the model's");
  }

  evaluate(history, ForwardMode::kTraining);

  // Projection q = p' - min(F(p') - s, 0) grad F(p'), then x_{t+1} = clamp(q, lo + s, hi - s).
  // The clamp: g = dL/dq is dL/dx_{t+1} with the clamped coordinates zeroed. The surface: for a
  // particle with F < s, d = F - s,
  //   dL/dp' = g - (g . grad F) grad F - d H g,   dL/dtheta -= (g . grad F) dF/dtheta + d g . d(grad F)/dtheta,
  // which is Sdf::vjp at p' with dL_dF = -(g . grad F) and dL_dgrad = -d g, plus g itself.
  g_ = dL_dnext;
  Eigen::RowVector3d lo, hi;
  const bool box = container_box(lo, hi);
  if (options_.project && (surface_ || box)) {
    integrate(history, pre_projection_);
    projected_ = pre_projection_;
    project_onto_surface(projected_, &inside_);
    if (box) {
      for (Index i = 0; i < n; ++i) {
        for (int d = 0; d < 3; ++d) {
          if (projected_(i, d) < lo[d] || projected_(i, d) > hi[d]) g_(i, d) = 0;
        }
      }
    }
    if (!inside_.empty()) {
      const auto m = static_cast<Index>(inside_.size());
      proj_points_.resize(m, 3);
      proj_dL_dgrad_.resize(m, 3);
      proj_dL_dF_.resize(m);
      proj_dL_dp_.setZero(m, 3);
      for (Index j = 0; j < m; ++j) {
        const Index i = inside_[static_cast<std::size_t>(j)];
        proj_points_.row(j) = pre_projection_.row(i);
        proj_dL_dF_[j] = -g_.row(i).dot(proj_gradients_.row(i));
        proj_dL_dgrad_.row(j) = -(proj_values_[i] - options_.projection_skin) * g_.row(i);
      }
      surface_->vjp(proj_points_, proj_dL_dF_, proj_dL_dgrad_, &proj_dL_dp_, dL_dtheta, which);
      for (Index j = 0; j < m; ++j) g_.row(inside_[static_cast<std::size_t>(j)]) += proj_dL_dp_.row(j);
    }
  }

  // p' = 2 x_t - x_{t-1} + a_norm * acc_std + acc_mean.
  const std::size_t last = history.size() - 1;
  dL_dhistory[last] += 2 * g_;
  dL_dhistory[last - 1] -= g_;
  const Index nodes = counts_.nodes;
  const Eigen::Vector3d& acc_std = model_->config().acc_std;
  dL_dout_.setZero(nodes, 3);
  for (Index i = 0; i < n; ++i) {
    for (int d = 0; d < 3; ++d) dL_dout_(i, d) = static_cast<T>(g_(i, d) * acc_std[d]);
  }

  dL_dnode_.setZero(nodes, node_feats_.cols());
  dL_dedge_.setZero(edge_feats_.rows(), edge_feats_.cols());
  model_->gnn().backward(model_->params(), node_feats_, edge_feats_, training_ws_, dL_dout_, dL_dweights, dL_dnode_,
                         dL_dedge_);

  FeatureInputs in;
  FeatureGradients grads;
  if (baseline_) {
    in.history = node_history_;
    in.types = types_;
    dL_dnode_history_.resize(history.size());
    for (Positions& g : dL_dnode_history_) g.setZero(nodes, 3);
    grads.history = dL_dnode_history_;
  } else {
    in.history = history;
    in.sdf_values = &sdf_values_;
    in.sdf_gradients = &sdf_gradients_;
    dL_dF_.setZero(n);
    dL_dgrad_.setZero(n, 3);
    grads.history = dL_dhistory;
    grads.sdf_values = &dL_dF_;
    grads.sdf_gradients = &dL_dgrad_;
  }
  model_->features().template vjp<T>(in, graph_, dL_dnode_, dL_dedge_, grads);
  if (baseline_) {
    // The surface particles are constants: only the fluid rows flow back.
    for (std::size_t k = 0; k < history.size(); ++k) dL_dhistory[k] += dL_dnode_history_[k].topRows(n);
  } else if (surface_) {
    sdf_sampler_.vjp(*surface_, history.back(), dL_dF_, dL_dgrad_, &dL_dhistory[last], dL_dtheta, which);
  }
}

template <class T>
std::size_t Simulator<T>::workspace_bytes() const {
  std::size_t b = inference_ws_.bytes() + training_ws_.bytes();
  const auto mat = [](const auto& m) { return static_cast<std::size_t>(m.size()) * sizeof(m(0)); };
  b += (graph_.senders.capacity() + graph_.receivers.capacity()) * sizeof(std::int32_t);
  for (const Positions& p : node_history_) b += mat(p);
  for (const Positions& p : dL_dnode_history_) b += mat(p);
  b += mat(sdf_values_) + mat(sdf_gradients_) + mat(node_feats_) + edge_feats_.capacity_bytes() + mat(out_);
  b += mat(pre_projection_) + mat(projected_) + mat(proj_points_) + mat(proj_dL_dgrad_) + mat(proj_dL_dp_) + mat(g_);
  b += mat(proj_values_) + mat(proj_dL_dF_) + mat(proj_gradients_);
  b += mat(dL_dout_) + mat(dL_dnode_) + dL_dedge_.capacity_bytes() + mat(dL_dF_) + mat(dL_dgrad_);
  b += sdf_sampler_.workspace_bytes();
  return b;
}

template class Simulator<float>;
template class Simulator<double>;

}  // namespace surfsup::model
