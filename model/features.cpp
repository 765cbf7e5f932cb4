#include "model/features.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"

namespace surfsup::model {
namespace {

using Eigen::Index;

// Node loops run on OpenMP threads only above this many nodes.
constexpr Index kParallelMinNodes = 2048;

double clip_unit(double x) { return std::clamp(x, -1.0, 1.0); }
// d clip(x, -1, 1) / dx.
double clip_unit_slope(double x) { return std::abs(x) <= 1 ? 1.0 : 0.0; }
// FeatureConfig::smooth_clip: clip(x, -1, 1) with its upper corner rounded off on [0, 1] by
// x + x^2 - x^3 (value 0 and slope 1 at 0, value 1 and slope 0 at 1), so the feature is C1 where a
// particle is R from the solid or a wall. The lower corner (R inside) is left: particles are not there.
double smooth_clip_unit(double x) { return x <= 0 ? std::max(x, -1.0) : x >= 1 ? 1.0 : x + x * x * (1.0 - x); }
double smooth_clip_unit_slope(double x) { return x < -1 ? 0.0 : x <= 0 ? 1.0 : x >= 1 ? 0.0 : (1.0 + 3.0 * x) * (1.0 - x); }

// The grad F taper s(x) of FeatureConfig::sdf_gradient_taper, x = F / R, and ds/dx.
double taper(double x) {
  if (x <= 0) return 1.0;
  if (x >= 1) return 0.0;
  return 1.0 - x * x * (3.0 - 2.0 * x);
}
double taper_slope(double x) { return x > 0 && x < 1 ? -6.0 * x * (1.0 - x) : 0.0; }

// The nearness ramp of one solid or wall at x = distance / R: 1 up to the onset a, then the taper
// stretched over [a, 1] (C1 at a and at 1), and d/dx.
double ramp(double x, double a) { return x <= a ? 1.0 : taper((x - a) / (1 - a)); }
double ramp_slope(double x, double a) { return x <= a ? 0.0 : taper_slope((x - a) / (1 - a)) / (1 - a); }

// A node's ramps t_a, once per node for the nearness and the contact block: the six walls (lower
// x, y, z, upper x, y, z; t = 0 without wall_features) at x_j = wall distance / R, with dt/dx_j, and
// the SDF's e_s = t_a(F / R) with de_s/dF (0 without F).
struct Ramps {
  double t[6] = {0, 0, 0, 0, 0, 0}, slope[6] = {0, 0, 0, 0, 0, 0};
  double es = 0, des_dF = 0;
};

Ramps ramps(const FeatureConfig& c, const Eigen::RowVector3d& p, const double* F) {
  const double inv_r = 1 / c.radius, a = c.nearness_onset;
  Ramps r;
  if (F) {
    r.es = ramp(*F * inv_r, a);
    r.des_dF = ramp_slope(*F * inv_r, a) * inv_r;
  }
  if (c.wall_features) {
    // One call per axis, not a loop over d: GCC 12's loop vectorizer with -march=native (AVX-512)
    // turned such a loop (in the contact block's first version) into code whose d = 0 slope came out
    // NaN where one of the two walls was beyond R (x > 1) and the other within the onset (x <= a);
    // -O2, -fno-tree-vectorize or no -march=native computed 0
    // (Features.ContactNormalsVjpMatchesFiniteDifferences caught it).
    const auto axis = [&](int d) {
      const double lower = (p[d] - c.container_lo[d]) * inv_r, upper = (c.container_hi[d] - p[d]) * inv_r;
      r.t[d] = ramp(lower, a);
      r.slope[d] = ramp_slope(lower, a);
      r.t[3 + d] = ramp(upper, a);
      r.slope[3 + d] = ramp_slope(upper, a);
    };
    axis(0);
    axis(1);
    axis(2);
  }
  return r;
}

// FeatureConfig::relative_velocities: a node's nearness to a solid, w = 1 - (1 - e_s) P with
// P = prod over the six walls of (1 - t_j), and its derivatives dw/dF and dw/dp (the current
// position, through the walls).
struct Nearness {
  double w = 0, dw_dF = 0;
  Eigen::Vector3d dw_dp = Eigen::Vector3d::Zero();
};

Nearness nearness(const FeatureConfig& c, const Ramps& r) {
  const double inv_r = 1 / c.radius;
  double q[6], dq_dp[6];  // walls: lower x, y, z, upper x, y, z
  for (int d = 0; d < 3; ++d) {
    q[d] = 1 - r.t[d];
    dq_dp[d] = -r.slope[d] * inv_r;
    q[3 + d] = 1 - r.t[3 + d];
    dq_dp[3 + d] = r.slope[3 + d] * inv_r;
  }
  double P = 1;
  for (double v : q) P *= v;
  Nearness n;
  n.w = 1 - (1 - r.es) * P;
  n.dw_dF = P * r.des_dF;
  for (int j = 0; j < 6; ++j) {
    if (dq_dp[j] == 0) continue;
    double others = 1;
    for (int i = 0; i < 6; ++i)
      if (i != j) others *= q[i];
    n.dw_dp[j % 3] += -(1 - r.es) * others * dq_dp[j];
  }
  return n;
}

// FeatureConfig::contact_normals: C = diag(c_x, c_y, c_z) + e_s g g^T with c_d = t_d + t_(3+d) (the
// two walls of axis d) and g = grad F (null: no SDF). The 6 stored entries Cxx, Cyy, Czz, Cxy, Cxz, Cyz.
Eigen::Matrix<double, 6, 1> contact_entries(const Ramps& r, const double* g) {
  Eigen::Matrix<double, 6, 1> e;
  e << r.t[0] + r.t[3], r.t[1] + r.t[4], r.t[2] + r.t[5], 0, 0, 0;
  if (g) {
    e[0] += r.es * g[0] * g[0];
    e[1] += r.es * g[1] * g[1];
    e[2] += r.es * g[2] * g[2];
    e[3] = r.es * g[0] * g[1];
    e[4] = r.es * g[0] * g[2];
    e[5] = r.es * g[1] * g[2];
  }
  return e;
}

// The contact slots' wall normal into the fluid: +e_d at the lower wall of axis d (j = d), -e_d
// at the upper one (j = 3 + d).
Eigen::RowVector3d wall_normal(int j) {
  Eigen::RowVector3d n = Eigen::RowVector3d::Zero();
  n[j % 3] = j < 3 ? 1.0 : -1.0;
  return n;
}

}  // namespace

std::string_view to_string(FeatureMode mode) {
  switch (mode) {
    case FeatureMode::kSurfsup: return "surfsup";
    case FeatureMode::kGnsBaseline: return "gns_baseline";
  }
  fail("to_string: FeatureMode value {} out of range", static_cast<int>(mode));
}

FeatureMode parse_feature_mode(std::string_view text) {
  for (const FeatureMode m : {FeatureMode::kSurfsup, FeatureMode::kGnsBaseline}) {
    if (text == to_string(m)) return m;
  }
  fail("feature mode '{}' is not one of: surfsup, gns_baseline", text);
}

void FeatureConfig::validate() const {
  if (!(radius > 0) || !std::isfinite(radius)) fail("FeatureConfig: radius {} must be positive and finite", radius);
  if (!(nearness_onset >= 0 && nearness_onset < 1))
    fail("FeatureConfig: nearness_onset {} must lie in [0, 1)", nearness_onset);
  if (!(sdf_gradient_stencil >= 0 && sdf_gradient_stencil < radius))
    fail("FeatureConfig: sdf_gradient_stencil {} m must lie in [0, radius = {})", sdf_gradient_stencil, radius);
  if (sdf_gradient_stencil != 0 && mode != FeatureMode::kSurfsup)
    fail("FeatureConfig: sdf_gradient_stencil is a SURFSUP setting (the {} mode has no SDF features)", to_string(mode));
  if (num_velocities < 1) fail("FeatureConfig: num_velocities {} must be at least 1", num_velocities);
  if (history_accelerations && num_velocities < 2)
    fail("FeatureConfig: history_accelerations needs num_velocities >= 2 (got {})", num_velocities);
  if (history_accelerations && (!acc_scale.allFinite() || (acc_scale.array() <= 0).any()))
    fail("FeatureConfig: acc_scale ({}, {}, {}) must be positive and finite", acc_scale[0], acc_scale[1], acc_scale[2]);
  if (contact_head && contact_normals) fail("FeatureConfig: contact_head and contact_normals both define the node term; set one");
  if (contact_head && mode == FeatureMode::kGnsBaseline && !wall_features)
    fail("FeatureConfig: contact_head in the GNS baseline mode needs wall_features (its only contacts are the walls)");
  if (!vel_mean.allFinite()) fail("FeatureConfig: vel_mean must be finite");
  if (!vel_std.allFinite() || (vel_std.array() <= 0).any()) {
    fail("FeatureConfig: vel_std ({}, {}, {}) must be positive and finite", vel_std[0], vel_std[1], vel_std[2]);
  }
  if (wall_features && (!container_lo.allFinite() || !container_hi.allFinite() ||
                        (container_hi.array() <= container_lo.array()).any())) {
    fail("FeatureConfig: container lo ({}, {}, {}) must lie below hi ({}, {}, {})", container_lo[0],
         container_lo[1], container_lo[2], container_hi[0], container_hi[1], container_hi[2]);
  }
}

FeatureBuilder::FeatureBuilder(const FeatureConfig& config) : config_(config) {
  config_.validate();
  Index col = 3 * config_.num_velocities;
  if (config_.history_accelerations) {
    layout_.accelerations = col;
    col += 3 * (config_.num_velocities - 1);
  }
  if (config_.wall_features) {
    layout_.walls = col;
    col += 6;
  }
  if (config_.mode == FeatureMode::kSurfsup) {
    layout_.sdf = col;
    col += 4;
  } else {
    layout_.types = col;
    col += kNumParticleTypes;
  }
  if (config_.nearness_feature) layout_.nearness = col++;
  if (config_.contact_normals) {
    layout_.contact = col;
    col += 6;
  }
  if (config_.contact_head) {
    layout_.contact_slots = col;
    layout_.num_contact_slots = (config_.wall_features ? 6 : 0) + (config_.mode == FeatureMode::kSurfsup ? 1 : 0);
    col += kContactSlotWidth * layout_.num_contact_slots;
  }
  layout_.dim = col;
  edge_dim_ = kEdgeFeatureDim + (config_.relative_velocities ? 3 * config_.num_velocities : 0);
}

void FeatureBuilder::check_inputs(const FeatureInputs& in, const Graph& graph) const {
  const auto frames = static_cast<std::size_t>(config_.num_velocities) + 1;
  if (in.history.size() != frames) fail("features: history has {} frames, expected {}", in.history.size(), frames);
  const Index n = in.history[0].rows();
  for (std::size_t k = 1; k < frames; ++k) {
    if (in.history[k].rows() != n) fail("features: history frame {} has {} rows, frame 0 has {}", k, in.history[k].rows(), n);
  }
  check_graph(graph, n, "features");
  if (config_.mode == FeatureMode::kSurfsup) {
    if (!in.sdf_values || !in.sdf_gradients) fail("features: SURFSUP mode needs F and grad F");
    if (in.sdf_values->size() != n || in.sdf_gradients->rows() != n) {
      fail("features: F has {} and grad F {} rows, expected {}", in.sdf_values->size(), in.sdf_gradients->rows(), n);
    }
  } else {
    if (static_cast<Index>(in.types.size()) != n) fail("features: {} particle types for {} nodes", in.types.size(), n);
    for (std::size_t i = 0; i < in.types.size(); ++i) {
      const auto t = static_cast<Index>(in.types[i]);
      if (t < 0 || t >= kNumParticleTypes) fail("features: node {} has particle type {}, not in [0, {})", i, t, kNumParticleTypes);
    }
  }
}

template <class T>
void FeatureBuilder::forward(const FeatureInputs& in, const Graph& graph, ad::MatRef<T> node,
                             ad::MatRef<T> edge) const {
  check_inputs(in, graph);
  const Index n = in.history[0].rows();
  const Index num_edges = graph.num_edges();
  if (node.rows() != n || node.cols() != layout_.dim) {
    fail("features: node output is {}x{}, expected {}x{}", node.rows(), node.cols(), n, layout_.dim);
  }
  if (edge.rows() != num_edges || edge.cols() != edge_dim_) {
    fail("features: edge output is {}x{}, expected {}x{}", edge.rows(), edge.cols(), num_edges, edge_dim_);
  }
  const Positions& p = in.history.back();
  const double inv_r = 1 / config_.radius;
  const auto clip = config_.smooth_clip ? smooth_clip_unit : clip_unit;
  const Eigen::Array3d inv_std = config_.vel_std.array().inverse();
  const Eigen::Array3d mean = config_.vel_mean.array();
  const Eigen::Array3d inv_acc = config_.acc_scale.array().inverse();
  const double inv_speed = 1 / config_.vel_std.mean();

#pragma omp parallel for schedule(static) if (n >= kParallelMinNodes)
  for (Index i = 0; i < n; ++i) {
    auto row = node.row(i);
    const bool uses_nearness = config_.relative_velocities || config_.nearness_feature;
    const Ramps r = uses_nearness || layout_.contact >= 0 || layout_.contact_slots >= 0
                        ? ramps(config_, p.row(i), layout_.sdf >= 0 ? &(*in.sdf_values)[i] : nullptr)
                        : Ramps{};
    const double w = uses_nearness ? nearness(config_, r).w : 1.0;
    if (layout_.nearness >= 0) row(layout_.nearness) = static_cast<T>(w);
    for (int k = 0; k < config_.num_velocities; ++k) {
      const auto uk = static_cast<std::size_t>(k);
      const Eigen::Array3d v = (in.history[uk + 1].row(i) - in.history[uk].row(i)).transpose().array();
      if (config_.relative_velocities)
        row.template segment<3>(3 * k) = (w * v * inv_std).template cast<T>().transpose();
      else
        row.template segment<3>(3 * k) = ((v - mean) * inv_std).template cast<T>().transpose();
    }
    if (layout_.accelerations >= 0) {
      for (int k = 0; k + 1 < config_.num_velocities; ++k) {
        const auto uk = static_cast<std::size_t>(k);
        const Eigen::Array3d a =
            (in.history[uk + 2].row(i) - 2 * in.history[uk + 1].row(i) + in.history[uk].row(i)).transpose().array();
        row.template segment<3>(layout_.accelerations + 3 * k) = (a * inv_acc).template cast<T>().transpose();
      }
    }
    if (layout_.walls >= 0) {
      for (int d = 0; d < 3; ++d) {
        row(layout_.walls + d) = static_cast<T>(clip((p(i, d) - config_.container_lo[d]) * inv_r));
        row(layout_.walls + 3 + d) = static_cast<T>(clip((config_.container_hi[d] - p(i, d)) * inv_r));
      }
    }
    if (layout_.sdf >= 0) {
      const double f = (*in.sdf_values)[i] * inv_r;
      row(layout_.sdf) = static_cast<T>(clip(f));
      // 1.0 * grad F is grad F bit for bit: untapered models see the features they were trained on.
      const double s = config_.sdf_gradient_taper ? taper(f) : 1.0;
      row.template segment<3>(layout_.sdf + 1) = (s * in.sdf_gradients->row(i)).template cast<T>();
    }
    if (layout_.types >= 0) {
      row.segment(layout_.types, kNumParticleTypes).setZero();
      row(layout_.types + static_cast<Index>(in.types[static_cast<std::size_t>(i)])) = T(1);
    }
    if (layout_.contact >= 0) {
      const bool sdf = layout_.sdf >= 0;
      const Eigen::RowVector3d grad = sdf ? Eigen::RowVector3d(in.sdf_gradients->row(i)) : Eigen::RowVector3d::Zero();
      row.template segment<6>(layout_.contact) = contact_entries(r, sdf ? grad.data() : nullptr).template cast<T>().transpose();
    }
    if (layout_.contact_slots >= 0) {
      const Eigen::RowVector3d v = in.history.back().row(i) - in.history[in.history.size() - 2].row(i);
      Index col = layout_.contact_slots;
      const auto slot = [&](double t, const Eigen::RowVector3d& normal) {
        row(col) = static_cast<T>(t);
        row.template segment<3>(col + 1) = normal.cast<T>();
        row(col + 4) = static_cast<T>(v.dot(normal) * inv_speed);
        col += kContactSlotWidth;
      };
      if (config_.wall_features)
        for (int j = 0; j < 6; ++j) slot(r.t[j], wall_normal(j));
      if (layout_.sdf >= 0) slot(r.es, in.sdf_gradients->row(i));
    }
  }

#pragma omp parallel for schedule(static) if (num_edges >= kParallelMinNodes * 16)
  for (Index e = 0; e < num_edges; ++e) {
    const auto ue = static_cast<std::size_t>(e);
    const Eigen::RowVector3d d = (p.row(graph.senders[ue]) - p.row(graph.receivers[ue])) * inv_r;
    edge.row(e).template head<3>() = d.cast<T>();
    edge(e, kEdgeNormColumn) = static_cast<T>(d.norm());
    if (config_.relative_velocities) {
      const std::int32_t snd = graph.senders[ue], rcv = graph.receivers[ue];
      for (int k = 0; k < config_.num_velocities; ++k) {
        const auto uk = static_cast<std::size_t>(k);
        const Eigen::Array3d dv = (in.history[uk + 1].row(snd) - in.history[uk].row(snd) - in.history[uk + 1].row(rcv) +
                                   in.history[uk].row(rcv))
                                      .transpose()
                                      .array();
        edge.row(e).template segment<3>(kEdgeFeatureDim + 3 * k) = (dv * inv_std).template cast<T>().transpose();
      }
    }
  }
}

template <class T>
void FeatureBuilder::vjp(const FeatureInputs& in, const Graph& graph, ad::ConstMatRef<T> dL_dnode,
                         ad::ConstMatRef<T> dL_dedge, const FeatureGradients& out) const {
  check_inputs(in, graph);
  const Index n = in.history[0].rows();
  const Index num_edges = graph.num_edges();
  if (dL_dnode.rows() != n || dL_dnode.cols() != layout_.dim) {
    fail("features vjp: dL_dnode is {}x{}, expected {}x{}", dL_dnode.rows(), dL_dnode.cols(), n, layout_.dim);
  }
  if (dL_dedge.rows() != num_edges || dL_dedge.cols() != edge_dim_) {
    fail("features vjp: dL_dedge is {}x{}, expected {}x{}", dL_dedge.rows(), dL_dedge.cols(), num_edges, edge_dim_);
  }
  const bool want_history = !out.history.empty();
  if (want_history) {
    if (out.history.size() != in.history.size()) {
      fail("features vjp: {} history gradients for {} frames", out.history.size(), in.history.size());
    }
    for (const Positions& g : out.history) {
      if (g.rows() != n) fail("features vjp: a history gradient has {} rows, expected {}", g.rows(), n);
    }
  }
  const bool want_sdf = layout_.sdf >= 0 && (out.sdf_values || out.sdf_gradients);
  if (want_sdf) {
    if (out.sdf_values && out.sdf_values->size() != n) fail("features vjp: dL_dF has {} rows, expected {}", out.sdf_values->size(), n);
    if (out.sdf_gradients && out.sdf_gradients->rows() != n) {
      fail("features vjp: dL_dgrad has {} rows, expected {}", out.sdf_gradients->rows(), n);
    }
  }
  if (!want_history && !want_sdf) return;

  const Positions& p = in.history.back();
  const double inv_r = 1 / config_.radius;
  const auto clip_slope = config_.smooth_clip ? smooth_clip_unit_slope : clip_unit_slope;
  const Eigen::RowVector3d inv_std = config_.vel_std.cwiseInverse().transpose();
  const Eigen::RowVector3d inv_acc = config_.acc_scale.cwiseInverse().transpose();
  const double inv_speed = 1 / config_.vel_std.mean();
  const std::size_t last = in.history.size() - 1;

#pragma omp parallel for schedule(static) if (n >= kParallelMinNodes)
  for (Index i = 0; i < n; ++i) {
    const auto g = dL_dnode.row(i).template cast<double>();
    // relative_velocities: node_k = w v_k / vel_std, w = nearness(p, F).
    Nearness near;
    double dL_dw = 0;
    const bool uses_nearness = config_.relative_velocities || config_.nearness_feature;
    const Ramps r = uses_nearness || layout_.contact >= 0 || layout_.contact_slots >= 0
                        ? ramps(config_, p.row(i), layout_.sdf >= 0 ? &(*in.sdf_values)[i] : nullptr)
                        : Ramps{};
    if (uses_nearness) near = nearness(config_, r);
    if (config_.relative_velocities) {
      for (int k = 0; k < config_.num_velocities; ++k) {
        const auto uk = static_cast<std::size_t>(k);
        const Eigen::RowVector3d v = in.history[uk + 1].row(i) - in.history[uk].row(i);
        dL_dw += g.template segment<3>(3 * k).cwiseProduct(inv_std).dot(v);
      }
    }
    if (layout_.nearness >= 0) dL_dw += g(layout_.nearness);
    if (want_history) {
      // v_k = history[k + 1] - history[k]
      const double wv = config_.relative_velocities ? near.w : 1.0;
      for (int k = 0; k < config_.num_velocities; ++k) {
        const auto uk = static_cast<std::size_t>(k);
        const Eigen::RowVector3d gv = wv * g.template segment<3>(3 * k).cwiseProduct(inv_std);
        out.history[uk + 1].row(i) += gv;
        out.history[uk].row(i) -= gv;
      }
      if (uses_nearness) out.history[last].row(i) += dL_dw * near.dw_dp.transpose();
      // a_k = history[k + 2] - 2 history[k + 1] + history[k]
      if (layout_.accelerations >= 0) {
        for (int k = 0; k + 1 < config_.num_velocities; ++k) {
          const auto uk = static_cast<std::size_t>(k);
          const Eigen::RowVector3d ga = g.template segment<3>(layout_.accelerations + 3 * k).cwiseProduct(inv_acc);
          out.history[uk + 2].row(i) += ga;
          out.history[uk + 1].row(i) -= 2 * ga;
          out.history[uk].row(i) += ga;
        }
      }
      if (layout_.walls >= 0) {
        for (int d = 0; d < 3; ++d) {
          const double lower = (p(i, d) - config_.container_lo[d]) * inv_r;
          const double upper = (config_.container_hi[d] - p(i, d)) * inv_r;
          out.history[last](i, d) += (g(layout_.walls + d) * clip_slope(lower) -
                                      g(layout_.walls + 3 + d) * clip_slope(upper)) * inv_r;
        }
      }
    }
    if (want_sdf) {
      const double f = (*in.sdf_values)[i] * inv_r;
      const Eigen::RowVector3d g_grad = g.template segment<3>(layout_.sdf + 1);
      if (out.sdf_values) {
        double dF = g(layout_.sdf) * clip_slope(f);
        if (config_.sdf_gradient_taper) dF += g_grad.dot(in.sdf_gradients->row(i)) * taper_slope(f);
        (*out.sdf_values)[i] += dF * inv_r + dL_dw * near.dw_dF;
      }
      if (out.sdf_gradients) out.sdf_gradients->row(i) += (config_.sdf_gradient_taper ? taper(f) : 1.0) * g_grad;
    }
    if (layout_.contact >= 0) {
      // A = dL/d(Cxx, Cyy, Czz, Cxy, Cxz, Cyz); C = diag(c) + e_s g g^T, dc_d/dp_d = (t'_d - t'_(3+d)) / R.
      const auto A = g.template segment<6>(layout_.contact);
      if (want_history)
        for (int d = 0; d < 3; ++d) out.history[last](i, d) += A[d] * ((r.slope[d] - r.slope[3 + d]) * inv_r);
      if (want_sdf) {
        const Eigen::RowVector3d gr = in.sdf_gradients->row(i);
        if (out.sdf_values) {
          const double quad = A[0] * gr[0] * gr[0] + A[1] * gr[1] * gr[1] + A[2] * gr[2] * gr[2] + A[3] * gr[0] * gr[1] +
                              A[4] * gr[0] * gr[2] + A[5] * gr[1] * gr[2];
          (*out.sdf_values)[i] += r.des_dF * quad;
        }
        if (out.sdf_gradients) {
          out.sdf_gradients->row(i) += r.es * Eigen::RowVector3d(2 * A[0] * gr[0] + A[3] * gr[1] + A[4] * gr[2],
                                                                  2 * A[1] * gr[1] + A[3] * gr[0] + A[5] * gr[2],
                                                                  2 * A[2] * gr[2] + A[4] * gr[0] + A[5] * gr[1]);
        }
      }
    }
    if (layout_.contact_slots >= 0) {
      // Slot (t, n, v_n): walls t = ramp(distance / R) with n constant; the surface t = e_s(F),
      // n = grad F; v_n = v . n / mean(vel_std) with v = history[last] - history[last - 1].
      const Eigen::RowVector3d v = in.history[last].row(i) - in.history[last - 1].row(i);
      Index col = layout_.contact_slots;
      Eigen::RowVector3d dv = Eigen::RowVector3d::Zero();
      if (config_.wall_features) {
        for (int j = 0; j < 6; ++j, col += kContactSlotWidth) {
          const double d_vn = g(col + 4) * inv_speed;
          dv += d_vn * wall_normal(j);
          if (want_history) out.history[last](i, j % 3) += g(col) * r.slope[j] * inv_r * (j < 3 ? 1.0 : -1.0);
        }
      }
      if (layout_.sdf >= 0) {
        const Eigen::RowVector3d gr = in.sdf_gradients->row(i);
        const double d_vn = g(col + 4) * inv_speed;
        dv += d_vn * gr;
        if (want_sdf && out.sdf_values) (*out.sdf_values)[i] += g(col) * r.des_dF;
        if (want_sdf && out.sdf_gradients) out.sdf_gradients->row(i) += g.template segment<3>(col + 1) + d_vn * v;
      }
      if (want_history) {
        out.history[last].row(i) += dv;
        out.history[last - 1].row(i) -= dv;
      }
    }
  }

  if (!want_history) return;
  // Edges add into both end nodes: one serial pass keeps the sums' order fixed.
  Positions& dL_dp = out.history[last];
  for (Index e = 0; e < num_edges; ++e) {
    const auto ue = static_cast<std::size_t>(e);
    const std::int32_t s = graph.senders[ue];
    const std::int32_t r = graph.receivers[ue];
    const Eigen::RowVector3d d = (p.row(s) - p.row(r)) * inv_r;
    const double norm = d.norm();
    Eigen::RowVector3d gd = dL_dedge.row(e).template head<3>().template cast<double>();
    if (norm > 0) gd += static_cast<double>(dL_dedge(e, kEdgeNormColumn)) / norm * d;
    gd *= inv_r;
    dL_dp.row(s) += gd;
    dL_dp.row(r) -= gd;
    if (config_.relative_velocities) {
      // (v_k,s - v_k,r) / vel_std, v_k = history[k + 1] - history[k]
      for (int k = 0; k < config_.num_velocities; ++k) {
        const auto uk = static_cast<std::size_t>(k);
        const Eigen::RowVector3d gv =
            dL_dedge.row(e).template segment<3>(kEdgeFeatureDim + 3 * k).template cast<double>().cwiseProduct(inv_std);
        out.history[uk + 1].row(s) += gv;
        out.history[uk].row(s) -= gv;
        out.history[uk + 1].row(r) -= gv;
        out.history[uk].row(r) += gv;
      }
    }
  }
}

#define SURFSUP_MODEL_INSTANTIATE(T)                                                                \
  template void FeatureBuilder::forward<T>(const FeatureInputs&, const Graph&, ad::MatRef<T>,      \
                                           ad::MatRef<T>) const;                                   \
  template void FeatureBuilder::vjp<T>(const FeatureInputs&, const Graph&, ad::ConstMatRef<T>,     \
                                       ad::ConstMatRef<T>, const FeatureGradients&) const;
SURFSUP_MODEL_INSTANTIATE(float)
SURFSUP_MODEL_INSTANTIATE(double)
#undef SURFSUP_MODEL_INSTANTIATE

}  // namespace surfsup::model
