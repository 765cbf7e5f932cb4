#include "model/gnn.h"

#include <gtest/gtest.h>
#include <omp.h>

#include <algorithm>
#include <numeric>

#include <Eigen/Geometry>

#include "ad/concat.h"
#include "ad/gather.h"
#include "ad/layer_norm.h"
#include "ad/linear.h"
#include "ad/relu.h"
#include "ad/scatter_add.h"
#include "core/error.h"
#include "model/envelope.h"
#include "tests/ad/expect_vjp.h"
#include "tests/model/scenes.h"

namespace surfsup::model {
namespace {

using ad::Index;
using ad::Mat;
using ad::ParamBuffer;

FeatureConfig feature_config(bool walls) {
  FeatureConfig c;
  c.radius = 0.1;
  c.vel_std = Eigen::Vector3d::Constant(2e-3);
  c.wall_features = walls;
  return c;
}

struct Inputs {
  Mat<double> node, edge;
  Graph graph;
};

// Positions history -> graph -> SURFSUP features (F and grad F of the test sphere).
Inputs make_inputs(const FeatureBuilder& fb, const std::vector<Positions>& history) {
  Inputs in;
  in.graph = radius_graph(history.back(), fb.config().radius);
  const test::SdfSample s = test::sphere_sdf(history.back());
  in.node.resize(history[0].rows(), fb.node_dim());
  in.edge.resize(in.graph.num_edges(), kEdgeFeatureDim);
  fb.forward<double>({history, &s.values, &s.gradients, {}}, in.graph, in.node, in.edge);
  return in;
}

// The network written out with unfused ops and the concatenated edge input [e, v_r, v_s]: the
// reference for the split first layer. Also reports the smallest |ReLU input| it saw.
struct Reference {
  Mat<double> out;
  double min_abs_preactivation = 1e300;
};

Mat<double> reference_mlp(const ad::Mlp<double>& mlp, const ParamBuffer<double>& p, const Mat<double>& x,
                          double& min_abs) {
  Mat<double> h = x;
  for (Index k = 0; k < mlp.num_layers(); ++k) {
    Mat<double> z(h.rows(), p.view(mlp.weight_slice(k)).cols());
    ad::linear_forward<double>(h, p.view(mlp.weight_slice(k)), p.view(mlp.bias_slice(k)), z);
    if (k + 1 < mlp.num_layers()) {
      min_abs = std::min(min_abs, z.cwiseAbs().minCoeff());
      ad::relu_forward<double>(z, z);
    }
    h = z;
  }
  if (mlp.config().layer_norm) {
    ad::LayerNormSaved<double> saved;
    ad::layer_norm_forward<double>(h, p.view(mlp.norm_gain_slice()), p.view(mlp.norm_bias_slice()), h, saved);
  }
  return h;
}

Reference reference_forward(const Gnn<double>& gnn, const ParamBuffer<double>& p, const Mat<double>& node,
                            const Mat<double>& edge, const Graph& graph) {
  // With the envelope, every message is scaled by u(|d| / R) before the sum by receiver.
  Eigen::VectorXd u = Eigen::VectorXd::Ones(edge.rows());
  if (gnn.config().edge_envelope)
    for (Index k = 0; k < edge.rows(); ++k) u(k) = edge_envelope(edge(k, kEdgeNormColumn));
  Reference r;
  const Index n = node.rows(), num_edges = edge.rows(), L = gnn.config().latent;
  const Index enc = gnn.config().encoder_in();
  const ad::RowIndex senders(graph.senders, n), receivers(graph.receivers, n);
  Mat<double> v = reference_mlp(gnn.node_encoder(), p, node.leftCols(enc), r.min_abs_preactivation);
  Mat<double> e = reference_mlp(gnn.edge_encoder(), p, edge, r.min_abs_preactivation);
  for (int m = 0; m < gnn.config().message_passing; ++m) {
    Mat<double> vr(num_edges, L), vs(num_edges, L), x(num_edges, 3 * L);
    ad::gather_forward<double>(v, receivers, vr);
    ad::gather_forward<double>(v, senders, vs);
    ad::concat_forward<double>({e, vr, vs}, x);
    const Mat<double> msg = reference_mlp(gnn.edge_mlp(m), p, x, r.min_abs_preactivation);
    e += msg;
    Mat<double> agg(n, L), y(n, 2 * L);
    const Mat<double> weighted = u.asDiagonal() * msg;
    ad::scatter_add_forward<double>(weighted, receivers, agg);
    ad::concat_forward<double>({agg, v}, y);
    v += reference_mlp(gnn.node_mlp(m), p, y, r.min_abs_preactivation);
  }
  if (gnn.config().contact_slots == 0) {
    r.out = reference_mlp(gnn.decoder(), p, v, r.min_abs_preactivation);
    return r;
  }
  // The contact head on [v_i, t, v_n, n_z] of every slot with t > 0 (r.out: its scalars).
  std::vector<Eigen::RowVectorXd> rows;
  for (Index i = 0; i < n; ++i) {
    for (Index a = 0; a < gnn.config().contact_slots; ++a) {
      const auto slot = node.row(i).segment(gnn.config().contact_slot_column + kContactSlotWidth * a, kContactSlotWidth);
      if (slot[0] <= 0) continue;
      Eigen::RowVectorXd x(L + 3);
      x << v.row(i), slot[0], slot[4], slot[3];
      rows.push_back(x);
    }
  }
  Mat<double> x(static_cast<Index>(rows.size()), L + 3);
  for (std::size_t k = 0; k < rows.size(); ++k) x.row(static_cast<Index>(k)) = rows[k];
  r.out = reference_mlp(gnn.decoder(), p, x, r.min_abs_preactivation);
  return r;
}

GnnConfig tiny_config(Index node_in, Index latent = 6, bool envelope = false, bool pairwise = false, bool contact = false) {
  GnnConfig c{latent, 2, 2, node_in, kEdgeFeatureDim, 3};
  c.edge_envelope = envelope;
  if (pairwise) {  // gated by node feature column 0, a made-up offset
    c.pairwise_decoder = true;
    c.gate_column = 0;
    c.out_offset = {0.1, -0.2, -0.35};
  }
  if (contact) {  // or by the contact matrix in columns 0-5, with an output scale
    c.gate_column = -1;
    c.contact_column = 0;
    c.out_scale = {0.5, 1.0, 2.0};
  }
  return c;
}

// The network of a test case (features and weights as slices of `p`), forward and VJP.
template <class Case>
Mat<double> case_forward(const Case& c, const ParamBuffer<double>& p, GnnWorkspace<double>& ws, ForwardMode mode) {
  ws.tile_scalars = c.tile_scalars;
  Mat<double> out(c.n(), 3);
  c.gnn.forward(p, p.view(c.node_slice), p.view(c.edge_slice), c.in.graph, ws, out, mode);
  return out;
}
template <class Case>
void case_vjp(const Case& c, const ParamBuffer<double>& p, const Eigen::VectorXd& w, ParamBuffer<double>& g) {
  GnnWorkspace<double> ws;
  case_forward(c, p, ws, ForwardMode::kTraining);
  c.gnn.backward(p, p.view(c.node_slice), p.view(c.edge_slice), ws, ad::test::as_mat(w, c.n(), 3), &g,
                 g.view(c.node_slice), g.view(c.edge_slice));
}

// Node and edge features and the network's parameters as slices of one buffer.
struct NetworkCase {
  // Edge tiles of about 4 edges (24 latent scalars / L = 6), so tiling and the chunked weight
  // gradients are exercised on a small graph.
  static constexpr Index kSmallTiles = 24;
  FeatureBuilder fb{feature_config(true)};
  Index tile_scalars = kSmallTiles;
  Inputs in;
  ParamBuffer<double> at;
  Index node_slice, edge_slice;
  Gnn<double> gnn;

  // n particles at one density (about 8 neighbours each).
  explicit NetworkCase(std::uint64_t seed, Index n = 16, Index latent = 6, bool envelope = false, bool pairwise = false,
                       bool contact = false)
      : in(make_inputs(fb, test::random_history(n, 6, 0.1, 0.2 * std::cbrt(n / 16.0), 2e-3, seed))),
        node_slice(at.add("node_feats", in.node.rows(), in.node.cols())),
        edge_slice(at.add("edge_feats", in.edge.rows(), in.edge.cols())),
        gnn(at, tiny_config(fb.node_dim(), latent, envelope, pairwise, contact)) {
    std::mt19937_64 rng(seed);
    ad::test::fill_random(at, rng);  // random biases and LayerNorm gains too
    at.view(node_slice) = in.node;
    at.view(edge_slice) = in.edge;
  }
  Index n() const { return in.node.rows(); }
  Mat<double> forward(const ParamBuffer<double>& p, GnnWorkspace<double>& ws, ForwardMode mode) const {
    return case_forward(*this, p, ws, mode);
  }
  void vjp(const ParamBuffer<double>& p, const Eigen::VectorXd& w, ParamBuffer<double>& g) const { case_vjp(*this, p, w, g); }
};

// The first seed from 20 whose ReLU inputs all stay 1e-3 from their kink, so that central
// differences at the default steps (1e-4, the stencil reaching 2e-4) do not cross one.
std::uint64_t seed_away_from_kinks(bool envelope, bool pairwise = false, bool contact = false) {
  std::uint64_t seed = 20;
  while (seed < 200) {
    const NetworkCase probe(seed, 16, 6, envelope, pairwise, contact);
    if (reference_forward(probe.gnn, probe.at, probe.in.node, probe.in.edge, probe.in.graph).min_abs_preactivation > 1e-3) break;
    ++seed;
  }
  return seed;
}

// The pairwise network's gradients against central differences (tolerance 1e-5), except the pair
// decoder's biases: a shift of its output bias adds the same vector to phi on both edges of every
// pair, which cancels exactly, and where an edge's ReLUs are on or off as its reverse's the hidden
// biases cancel too; their gradients are zero or rounding-sized, so they are left out here.
// Returns those biases' slice names.
template <class Case>
std::vector<std::string> expect_pairwise_vjp_matches_fd(const Case& c) {
  std::vector<std::string> biases;
  for (int k = 0; k < c.gnn.pair_decoder()->num_layers(); ++k) biases.push_back(fmt::format("pair_decoder/linear_{}/b", k));
  ad::test::expect_vjp_matches_fd(
      c.at,
      [&](const ParamBuffer<double>& p) {
        GnnWorkspace<double> w;
        return ad::test::flat(c.forward(p, w, ForwardMode::kInference));
      },
      [&](const ParamBuffer<double>& p, const Eigen::VectorXd& w, ParamBuffer<double>& g) { c.vjp(p, w, g); }, {}, 1e-5,
      biases);
  return biases;
}

TEST(Gnn, SplitFirstEdgeLayerEqualsConcatenatedForm) {
  const NetworkCase c(21, 40);
  GnnWorkspace<double> ws;
  const Mat<double> out = c.forward(c.at, ws, ForwardMode::kInference);
  const Reference ref = reference_forward(c.gnn, c.at, c.in.node, c.in.edge, c.in.graph);
  EXPECT_LT(ad::test::max_rel_diff(out, ref.out), 1e-12);
}

TEST(Gnn, GradientsOfParametersAndInputsMatchFiniteDifferences) {
  // A seed whose ReLU inputs all stay 1e-3 from their kink, so the default finite-difference steps
  // (1e-4, the stencil reaching 2e-4) do not cross one; smaller steps drown in rounding here.
  const NetworkCase c(20);
  ASSERT_GT(c.in.graph.num_edges(), 5 * c.n());
  GnnWorkspace<double> probe;
  c.forward(c.at, probe, ForwardMode::kInference);
  ASSERT_GT(probe.tiles.size(), 8u);  // the edge blocks run tiled
  ASSERT_GT(reference_forward(c.gnn, c.at, c.in.node, c.in.edge, c.in.graph).min_abs_preactivation, 1e-3);
  ad::test::expect_vjp_matches_fd(
      c.at,
      [&](const ParamBuffer<double>& p) {
        GnnWorkspace<double> ws;
        return ad::test::flat(c.forward(p, ws, ForwardMode::kInference));
      },
      [&](const ParamBuffer<double>& p, const Eigen::VectorXd& w, ParamBuffer<double>& g) { c.vjp(p, w, g); });
}

TEST(Gnn, EnvelopedAggregationEqualsTheUnfusedFormAndItsGradientsMatchFiniteDifferences) {
  // The envelope weighs each message by u(|d| / R) in the sum by receiver: the fused tiles agree
  // with the op-by-op network, and the gradients (through u into the edge features' |d| column
  // too) match central differences.
  const std::uint64_t seed = seed_away_from_kinks(true);
  const NetworkCase c(seed, 16, 6, true);
  GnnWorkspace<double> ws;
  const Mat<double> out = c.forward(c.at, ws, ForwardMode::kInference);
  const Reference ref = reference_forward(c.gnn, c.at, c.in.node, c.in.edge, c.in.graph);
  EXPECT_LT(ad::test::max_rel_diff(out, ref.out), 1e-12);
  const NetworkCase plain(seed);
  GnnWorkspace<double> ws_plain;
  EXPECT_GT(ad::test::max_rel_diff(out, plain.forward(plain.at, ws_plain, ForwardMode::kInference)), 1e-3);
  ASSERT_GT(ref.min_abs_preactivation, 1e-3);
  // Tolerance 1e-5: the envelope shrinks the edge encoder's gradients to a few 1e-6, where the
  // differences' rounding shows (measured: at the worst entry, 2.7973e-6, the differences at steps
  // 1e-4 and 1e-5 disagree by 1.6e-10, and the VJP lies 1.8e-11 from the former).
  ad::test::expect_vjp_matches_fd(
      c.at,
      [&](const ParamBuffer<double>& p) {
        GnnWorkspace<double> w;
        return ad::test::flat(c.forward(p, w, ForwardMode::kInference));
      },
      [&](const ParamBuffer<double>& p, const Eigen::VectorXd& w, ParamBuffer<double>& g) { c.vjp(p, w, g); }, {},
      1e-5);
}

// The pairwise decoder: its gradients (parameters, node features including the gate column, edge
// features including the envelope's |d|) match central differences, and the pair terms cancel:
// with every gate 0 the outputs' mean is the offset whatever the weights.
TEST(Gnn, PairwiseDecoderGradientsMatchFiniteDifferencesAndItsPairTermsCancel) {
  for (const bool envelope : {false, true}) {
    SCOPED_TRACE(envelope ? "envelope" : "plain sums");
    NetworkCase c(seed_away_from_kinks(envelope, true), 16, 6, envelope, true);
    ASSERT_NE(c.gnn.pair_decoder(), nullptr);
    // The pair decoder's biases are checked below, not by relative error.
    const std::vector<std::string> biases = expect_pairwise_vjp_matches_fd(c);
    const auto f = [&](const ParamBuffer<double>& p) {
      GnnWorkspace<double> w;
      return ad::test::flat(c.forward(p, w, ForwardMode::kInference));
    };
    const auto vjp = [&](const ParamBuffer<double>& p, const Eigen::VectorXd& w, ParamBuffer<double>& g) { c.vjp(p, w, g); };
    {
      ParamBuffer<double> shifted = c.at;
      shifted.view(biases.back()).array() += 1.0;
      EXPECT_LT((f(shifted) - f(c.at)).cwiseAbs().maxCoeff(), 1e-12);
      ParamBuffer<double> g = c.at.zeros_like();
      vjp(c.at, Eigen::VectorXd::Ones(f(c.at).size()), g);
      EXPECT_LT(g.view(biases.back()).cwiseAbs().maxCoeff(), 1e-12);
    }
    // Training and inference forwards agree (the edge latents are kept differently).
    GnnWorkspace<double> wi, wt;
    EXPECT_LT(ad::test::max_rel_diff(c.forward(c.at, wi, ForwardMode::kInference), c.forward(c.at, wt, ForwardMode::kTraining)),
              1e-13);
    c.at.view(c.node_slice).col(0).setZero();  // every gate shut
    GnnWorkspace<double> ws;
    const Mat<double> out = c.forward(c.at, ws, ForwardMode::kInference);
    const Eigen::RowVector3d mean = out.colwise().mean();
    EXPECT_LT((mean - Eigen::RowVector3d(0.1, -0.2, -0.35)).cwiseAbs().maxCoeff(), 1e-14);
    EXPECT_GT((out.rowwise() - mean).cwiseAbs().maxCoeff(), 1e-3);  // while each node's output is its own
  }
}

// The contact gate: gradients (parameters, node features including the 6 contact columns, which
// enter the node term and the encoder) match central differences, and with every contact matrix
// zero the outputs' mean is the offset whatever the weights.
TEST(Gnn, ContactGateGradientsMatchFiniteDifferencesAndAZeroContactShutsTheNodeTerm) {
  NetworkCase c(seed_away_from_kinks(true, true, true), 16, 6, true, true, true);
  ASSERT_GE(c.fb.node_dim(), 6);
  expect_pairwise_vjp_matches_fd(c);
  GnnWorkspace<double> wi, wt;
  EXPECT_LT(ad::test::max_rel_diff(c.forward(c.at, wi, ForwardMode::kInference), c.forward(c.at, wt, ForwardMode::kTraining)),
            1e-13);
  c.at.view(c.node_slice).leftCols(6).setZero();
  GnnWorkspace<double> ws;
  const Mat<double> out = c.forward(c.at, ws, ForwardMode::kInference);
  const Eigen::RowVector3d mean = out.colwise().mean();
  EXPECT_LT((mean - Eigen::RowVector3d(0.1, -0.2, -0.35)).cwiseAbs().maxCoeff(), 1e-14);
  EXPECT_GT((out.rowwise() - mean).cwiseAbs().maxCoeff(), 1e-3);
  // Both gates at once, or the contact gate without the pairwise decoder, are refused.
  GnnConfig bad = tiny_config(c.fb.node_dim(), 6, true, true, true);
  bad.gate_column = 0;
  EXPECT_THROW(bad.validate(), Error);
  bad = tiny_config(c.fb.node_dim(), 6, true, false, true);
  EXPECT_THROW(bad.validate(), Error);
}

// The contact head's network: 16 particles in [0.1, 0.3]^3 in a container of [0.03, 0.36]^3 (R
// 0.1), so some are within R of walls and of the test sphere and some of nothing. Slots out of
// reach (t = 0) get t = -0.5: still out of reach, and central differences in t do not cross 0.
struct HeadCase {
  Index tile_scalars = 24;  // small tiles, as NetworkCase's
  FeatureBuilder fb;
  Inputs in;
  ParamBuffer<double> at;
  Index node_slice, edge_slice;
  Gnn<double> gnn;

  static FeatureConfig head_features() {
    FeatureConfig c = feature_config(true);
    c.nearness_feature = true;
    c.contact_head = true;
    c.container_lo = Eigen::Vector3d::Constant(0.03);
    c.container_hi = Eigen::Vector3d::Constant(0.36);
    return c;
  }
  // A contact step: v_n in units of 1 m per frame, a softness of 0.3, a made-up output mean.
  static GnnConfig head_config(const FeatureBuilder& fb, bool envelope, ContactStep step = ContactStep::kFree,
                               double restitution = 1.0) {
    GnnConfig c = tiny_config(fb.node_dim(), 6, envelope, true);
    c.gate_column = -1;
    c.contact_slot_column = fb.layout().contact_slots;
    c.contact_slots = fb.layout().num_contact_slots;
    c.out_scale = {0.5, 1.0, 2.0};
    if (step != ContactStep::kFree) {
      c.contact_step = step;
      c.contact_speed_scale = 1.0;
      c.contact_softness = 0.3;
      c.out_mean = {0.01, 0.02, -0.03};
    }
    c.contact_restitution = restitution;
    return c;
  }
  HeadCase(std::uint64_t seed, bool envelope, ContactStep step = ContactStep::kFree, double restitution = 1.0)
      : fb(head_features()),
        in(make_inputs(fb, test::random_history(16, 6, 0.1, 0.2, 2e-3, seed))),
        node_slice(at.add("node_feats", in.node.rows(), in.node.cols())),
        edge_slice(at.add("edge_feats", in.edge.rows(), in.edge.cols())),
        gnn(at, head_config(fb, envelope, step, restitution)) {
    std::mt19937_64 rng(seed);
    ad::test::fill_random(at, rng);
    for (Index i = 0; i < in.node.rows(); ++i)
      for (Index a = 0; a < fb.layout().num_contact_slots; ++a) {
        double& t = in.node(i, fb.layout().contact_slots + kContactSlotWidth * a);
        if (t == 0) t = -0.5;
      }
    at.view(node_slice) = in.node;
    at.view(edge_slice) = in.edge;
  }
  Index n() const { return in.node.rows(); }
  Index contacts() const {
    Index k = 0;
    for (Index a = 0; a < fb.layout().num_contact_slots; ++a)
      k += (in.node.col(fb.layout().contact_slots + kContactSlotWidth * a).array() > 0).count();
    return k;
  }
  Mat<double> forward(const ParamBuffer<double>& p, GnnWorkspace<double>& ws, ForwardMode mode) const {
    return case_forward(*this, p, ws, mode);
  }
  void vjp(const ParamBuffer<double>& p, const Eigen::VectorXd& w, ParamBuffer<double>& g) const { case_vjp(*this, p, w, g); }
};

// The contact head: gradients (parameters; node features, the slots' t, n and v_n among them;
// edge features) match central differences; with the pair terms off, each node's own term is
// sum_a t_a s_a sigma S^-1 n_a: zero for a node out of reach (the output is the offset, exactly),
// along the one normal for a node with one contact; a slot out of reach is never read.
// With the inelastic step, a node with one contact leaves it with the normal velocity u' in
// [u, max(u, 0)]: the approach u < 0 reduced, never reversed, and nothing for a leaving node.
// With the passive step, |u'| <= max(|w|, |u|) + 3 delta / 2 (w = v . n, the speed it came with),
// and the push is the free head's wherever that one adds no normal speed (|u + q| <= |w|) or is
// within delta; some pushes are bounded, some are not.
// restitution: the passive step's e (GnnConfig::contact_restitution).
void expect_contact_head_properties(ContactStep step, double restitution = 1.0) {
  SCOPED_TRACE(std::string(to_string(step)) + " restitution " + std::to_string(restitution));
  const bool inelastic = step == ContactStep::kInelastic, passive = step == ContactStep::kPassive;
  std::uint64_t seed = 20;
  for (; seed < 200; ++seed) {
    const HeadCase probe(seed, true, step, restitution);
    if (reference_forward(probe.gnn, probe.at, probe.in.node, probe.in.edge, probe.in.graph).min_abs_preactivation > 1e-3) break;
  }
  HeadCase c(seed, true, step, restitution);
  const Index slots = c.fb.layout().num_contact_slots, col0 = c.fb.layout().contact_slots;
  ASSERT_EQ(slots, 7);
  ASSERT_GE(c.contacts(), 6) << "too few contacts for the check to mean anything";
  ASSERT_LE(c.contacts(), c.n() * slots - 20);
  EXPECT_EQ(c.gnn.node_encoder().config().in_dim, col0);  // the encoder does not read the slots
  expect_pairwise_vjp_matches_fd(c);
  GnnWorkspace<double> wi, wt;
  const Mat<double> base = c.forward(c.at, wi, ForwardMode::kInference);
  EXPECT_LT(ad::test::max_rel_diff(base, c.forward(c.at, wt, ForwardMode::kTraining)), 1e-13);

  // A slot out of reach: its normal and speed may be anything.
  ParamBuffer<double> moved = c.at;
  auto node = moved.view(c.node_slice);
  for (Index i = 0; i < c.n(); ++i)
    for (Index a = 0; a < slots; ++a)
      if (node(i, col0 + kContactSlotWidth * a) <= 0) node.row(i).segment(col0 + kContactSlotWidth * a + 1, 4).setConstant(7.0);
  GnnWorkspace<double> wm;
  EXPECT_EQ(c.forward(moved, wm, ForwardMode::kInference), base);

  // Pair terms off: the own term by node.
  ParamBuffer<double> own = c.at;
  const ad::Mlp<double>& pd = *c.gnn.pair_decoder();
  own.view(pd.weight_slice(pd.num_layers() - 1)).setZero();
  own.view(pd.bias_slice(pd.num_layers() - 1)).setZero();
  GnnWorkspace<double> wo, wf;
  const Mat<double> out = c.forward(own, wo, ForwardMode::kInference);
  // The passive check's reference: the same weights and inputs without a contact step.
  const Mat<double> out_free = passive ? HeadCase(seed, true).forward(own, wf, ForwardMode::kInference) : Mat<double>();
  // With a restitution below 1, the elastic bound's output for the same weights: some contact must
  // leave with a smaller normal speed than there (the restitution acts), none with a larger one.
  GnnWorkspace<double> we;
  const bool restituted = passive && restitution < 1;
  const Mat<double> out_elastic =
      restituted ? HeadCase(seed, true, step).forward(own, we, ForwardMode::kInference) : Mat<double>();
  int held_back = 0;
  const Eigen::RowVector3d offset(0.1, -0.2, -0.35), S(0.5, 1.0, 2.0);
  const double delta = 0.3;
  int lone = 0, single = 0, bounded = 0, unbounded = 0;
  for (Index i = 0; i < c.n(); ++i) {
    std::vector<Index> active;
    for (Index a = 0; a < slots; ++a)
      if (c.in.node(i, col0 + kContactSlotWidth * a) > 0) active.push_back(a);
    const Eigen::RowVector3d metres = (out.row(i) - offset).cwiseProduct(S);
    if (active.empty()) {
      EXPECT_EQ(out.row(i), offset) << "node " << i;
      ++lone;
    } else if (active.size() == 1) {
      const auto slot = c.in.node.row(i).segment(col0 + kContactSlotWidth * active[0], kContactSlotWidth);
      const Eigen::RowVector3d nrm = slot.segment<3>(1);
      EXPECT_LT(metres.cross(nrm).norm(), 1e-12 * (1 + metres.norm())) << "node " << i;
      if (inelastic) {
        // y_0 = S offset + mean (no pair terms); u = v_n + y_0 . n; u' = u + push.
        const Eigen::RowVector3d y0 = offset.cwiseProduct(S) + Eigen::RowVector3d(0.01, 0.02, -0.03);
        const double u = slot[4] + y0.dot(nrm), push = metres.dot(nrm) / nrm.squaredNorm();
        EXPECT_GE(push, 0.0) << "node " << i;
        EXPECT_LE(u + push, std::max(u, 0.0) + 1e-12) << "node " << i;
        if (push > 1e-6) ++single;
      } else if (passive) {
        const Eigen::RowVector3d y0 = offset.cwiseProduct(S) + Eigen::RowVector3d(0.01, 0.02, -0.03);
        const double w = slot[4], u = w + y0.dot(nrm), push = metres.dot(nrm) / nrm.squaredNorm();
        const double q = (out_free.row(i) - offset).cwiseProduct(S).dot(nrm) / nrm.squaredNorm();
        const double e = restitution;
        EXPECT_LE(std::abs(u + push), std::max(e * std::abs(w), std::abs(u)) + 1.5 * delta + 1e-12) << "node " << i;
        if (restituted) {
          const double elastic = (out_elastic.row(i) - offset).cwiseProduct(S).dot(nrm) / nrm.squaredNorm();
          // Both bounds close in on 0, so the normal velocity it leaves with is nearer 0.
          EXPECT_LE(std::abs(u + push), std::abs(u + elastic) + 1e-12) << "node " << i;
          if (std::abs(u + push) < std::abs(u + elastic) - 1e-6) ++held_back;
        }
        if (std::abs(u + q) <= e * std::abs(w) || std::abs(q) <= delta) {
          EXPECT_NEAR(push, q, 1e-12 * (1 + std::abs(q))) << "node " << i;
          ++unbounded;
        } else if (std::abs(push - q) > 1e-6) {
          ++bounded;
        }
        ++single;
      } else {
        EXPECT_GT(metres.norm(), 1e-6);
        ++single;
      }
    }
  }
  EXPECT_GT(lone, 0);
  EXPECT_GT(single, 0);
  if (passive) {
    EXPECT_GT(bounded, 0);
    EXPECT_GT(unbounded, 0);
  }
  if (restituted) EXPECT_GT(held_back, 0);

  // The head without the pairwise decoder, or with another gate, is refused.
  GnnConfig bad = HeadCase::head_config(c.fb, true);
  bad.gate_column = 0;
  EXPECT_THROW(bad.validate(), Error);
  bad = HeadCase::head_config(c.fb, true);
  bad.contact_slot_column -= 1;
  EXPECT_THROW(bad.validate(), Error);
  bad = HeadCase::head_config(c.fb, true);
  bad.pairwise_decoder = false;
  bad.out_offset = {0, 0, 0};
  EXPECT_THROW(bad.validate(), Error);
  bad = HeadCase::head_config(c.fb, true, ContactStep::kPassive);
  bad.contact_softness = 0;
  EXPECT_THROW(bad.validate(), Error);
  // A restitution outside [0, 1], or on a step that has no bound, is refused.
  bad = HeadCase::head_config(c.fb, true, ContactStep::kPassive, 1.01);
  EXPECT_THROW(bad.validate(), Error);
  bad = HeadCase::head_config(c.fb, true, ContactStep::kPassive, -0.1);
  EXPECT_THROW(bad.validate(), Error);
  bad = HeadCase::head_config(c.fb, true, ContactStep::kFree, 0.5);
  EXPECT_THROW(bad.validate(), Error);
}

TEST(Gnn, ContactHeadGradientsMatchFiniteDifferencesAndItPushesAlongTheContactNormalsOnly) {
  expect_contact_head_properties(ContactStep::kFree);
}

TEST(Gnn, InelasticContactsGradientsMatchFiniteDifferencesAndTheyNeverReverseAnApproach) {
  expect_contact_head_properties(ContactStep::kInelastic);
}

TEST(Gnn, PassiveContactsGradientsMatchFiniteDifferencesAndTheyAddNoNormalSpeed) {
  expect_contact_head_properties(ContactStep::kPassive);
}

// contact_restitution = e: a contact sends back at most e of an approach (e = 0: none, e = 0.5:
// half), and the step's gradients still match central differences.
TEST(Gnn, PassiveContactsWithARestitutionSendBackAtMostThatShareOfAnApproach) {
  expect_contact_head_properties(ContactStep::kPassive, 0.0);
  expect_contact_head_properties(ContactStep::kPassive, 0.5);
}

TEST(Gnn, EnvelopeIsOneAtZeroAndVanishesSmoothlyAtTheRadius) {
  EXPECT_EQ(edge_envelope(0.0), 1.0);
  EXPECT_EQ(edge_envelope_derivative(0.0), 0.0);
  EXPECT_NEAR(edge_envelope(1.0 - 1e-6), 0.0, 1e-14);
  EXPECT_EQ(edge_envelope(1.0), 0.0);
  EXPECT_EQ(edge_envelope(1.5), 0.0);
  EXPECT_NEAR(edge_envelope_derivative(1.0 - 1e-6), 0.0, 1e-9);
  for (double x : {0.1, 0.35, 0.6, 0.9, 0.99}) {
    const double h = 1e-6;
    EXPECT_NEAR(edge_envelope_derivative(x), (edge_envelope(x + h) - edge_envelope(x - h)) / (2 * h), 1e-8) << x;
    EXPECT_GT(edge_envelope(x), 0.0);
    EXPECT_LT(edge_envelope(x), 1.0);
  }
}

// Gradients of everything (parameters, node and edge features) from one backward, flattened.
Eigen::VectorXd all_gradients(const NetworkCase& c, GnnWorkspace<double>& ws, const Mat<double>& dL_dout) {
  ParamBuffer<double> g = c.at.zeros_like();
  c.forward(c.at, ws, ForwardMode::kTraining);
  c.gnn.backward(c.at, c.at.view(c.node_slice), c.at.view(c.edge_slice), ws, dL_dout, &g, g.view(c.node_slice),
                 g.view(c.edge_slice));
  return g.values();
}

TEST(Gnn, TileSizeChangesNothingButRounding) {
  NetworkCase c(7, 120);
  std::mt19937_64 rng(1);
  const Mat<double> dL_dout = ad::test::random_mat<double>(c.n(), 3, rng);
  GnnWorkspace<double> one_tile, small_tiles;
  c.tile_scalars = Index{1} << 20;
  const Mat<double> out_one = c.forward(c.at, one_tile, ForwardMode::kInference);
  const Eigen::VectorXd grad_one = all_gradients(c, one_tile, dL_dout);
  ASSERT_EQ(one_tile.tiles.size(), 1u);
  c.tile_scalars = NetworkCase::kSmallTiles;
  const Mat<double> out_small = c.forward(c.at, small_tiles, ForwardMode::kInference);
  const Eigen::VectorXd grad_small = all_gradients(c, small_tiles, dL_dout);
  ASSERT_GT(small_tiles.tiles.size(), 16u);  // more tiles than gradient chunks
  EXPECT_LT(ad::test::max_rel_diff(out_small, out_one), 1e-12);
  EXPECT_LT(ad::test::max_rel_diff(grad_small, grad_one), 1e-12);
}

TEST(Gnn, SameResultsOnOneAndTwoThreads) {
  NetworkCase c(8, 500, 16);  // E x L above the threshold for running tiles on threads
  c.tile_scalars = 16 * 64;
  ASSERT_GT(c.in.graph.num_edges() * 16, Index{1} << 15);
  std::mt19937_64 rng(2);
  const Mat<double> dL_dout = ad::test::random_mat<double>(c.n(), 3, rng);
  const int threads = omp_get_max_threads();
  omp_set_num_threads(1);
  GnnWorkspace<double> serial;
  const Mat<double> out_serial = c.forward(c.at, serial, ForwardMode::kInference);
  const Eigen::VectorXd grad_serial = all_gradients(c, serial, dL_dout);
  omp_set_num_threads(2);
  GnnWorkspace<double> parallel;
  const Mat<double> out_parallel = c.forward(c.at, parallel, ForwardMode::kInference);
  const Eigen::VectorXd grad_parallel = all_gradients(c, parallel, dL_dout);
  omp_set_num_threads(threads);
  EXPECT_EQ(parallel.tile_scratch.size(), 2u);
  // A workspace whose forward ran on one thread can run its backward on two.
  omp_set_num_threads(1);
  GnnWorkspace<double> mixed;
  c.forward(c.at, mixed, ForwardMode::kTraining);
  omp_set_num_threads(2);
  ParamBuffer<double> g = c.at.zeros_like();
  c.gnn.backward(c.at, c.at.view(c.node_slice), c.at.view(c.edge_slice), mixed, dL_dout, &g, nullptr, nullptr);
  omp_set_num_threads(threads);
  EXPECT_EQ(mixed.tile_scratch.size(), 2u);
  const Index params_begin = c.at.slice(c.edge_slice + 1).offset;  // the network's own slices
  const Index params_size = c.at.size() - params_begin;
  EXPECT_LT(ad::test::max_rel_diff(g.values().tail(params_size), grad_serial.tail(params_size)), 1e-13);
  // The edge blocks are bitwise independent of the thread count; Eigen's GEMMs on the N-row MLPs
  // block their products by thread count, so the whole agrees to rounding.
  EXPECT_LT(ad::test::max_rel_diff(out_parallel, out_serial), 1e-13);
  EXPECT_LT(ad::test::max_rel_diff(grad_parallel, grad_serial), 1e-13);
}

TEST(Gnn, BackwardAdds) {
  const NetworkCase c(3);
  ad::test::expect_vjp_adds(c.at, c.n() * 3,
                            [&](const ParamBuffer<double>& p, const Eigen::VectorXd& w, ParamBuffer<double>& g) {
                              c.vjp(p, w, g);
                            });
}

TEST(Gnn, InferenceAndTrainingForwardsAgreeAndWorkspacesAreReused) {
  const NetworkCase c(5, 60);
  GnnWorkspace<double> ws;
  const Mat<double> inference = c.forward(c.at, ws, ForwardMode::kInference);
  const std::size_t inference_bytes = ws.bytes();
  const double* latent = ws.edge_latents[0].data();
  EXPECT_EQ(c.forward(c.at, ws, ForwardMode::kInference), inference);
  EXPECT_EQ(ws.edge_latents[0].data(), latent);
  EXPECT_EQ(ws.bytes(), inference_bytes);
  const Mat<double> training = c.forward(c.at, ws, ForwardMode::kTraining);
  // Same arithmetic, but a tile's rows sit at other addresses, and Eigen's small products use
  // fused multiply-adds on aligned packets only: agreement to rounding, not bit for bit.
  EXPECT_LT(ad::test::max_rel_diff(training, inference), 1e-14);
  EXPECT_GT(ws.bytes(), inference_bytes);  // every block's activations
  const std::size_t training_bytes = ws.bytes();
  ParamBuffer<double> g = c.at.zeros_like();
  const Mat<double> dL_dout = Mat<double>::Ones(c.n(), 3);
  c.gnn.backward(c.at, c.at.view(c.node_slice), c.at.view(c.edge_slice), ws, dL_dout, &g, nullptr, nullptr);
  const std::size_t after_backward = ws.bytes();
  const double* scratch = ws.d_edge.data();
  c.forward(c.at, ws, ForwardMode::kTraining);
  c.gnn.backward(c.at, c.at.view(c.node_slice), c.at.view(c.edge_slice), ws, dL_dout, &g, nullptr, nullptr);
  EXPECT_EQ(ws.d_edge.data(), scratch);
  EXPECT_EQ(ws.bytes(), after_backward);
  EXPECT_GT(after_backward, training_bytes);
}

TEST(Gnn, ASmallerGraphReusesTheWorkspaceOfALargerOne) {
  // As in a rollout, where the edge count changes every step: after the largest graph, smaller ones
  // allocate nothing (no buffer moves, the bytes held stay) and give a fresh workspace's results.
  const NetworkCase large(9, 80), small(9, 50);
  ASSERT_LT(small.in.graph.num_edges(), large.in.graph.num_edges());
  const Mat<double> dL_dout_large = Mat<double>::Ones(large.n(), 3);
  const Mat<double> dL_dout_small = Mat<double>::Ones(small.n(), 3);
  GnnWorkspace<double> ws;
  all_gradients(large, ws, dL_dout_large);
  const std::size_t bytes = ws.bytes();
  const double* edge_latent = ws.edge_latents[1].data();
  const double* saved_hidden = ws.edge_blocks[0].hidden[0].data();
  const double* d_edge = ws.d_edge.data();
  const double* encoder_hidden = ws.edge_encoder.hidden[0].data();
  const Eigen::VectorXd reused = all_gradients(small, ws, dL_dout_small);
  EXPECT_EQ(ws.bytes(), bytes);
  EXPECT_EQ(ws.edge_latents[1].data(), edge_latent);
  EXPECT_EQ(ws.edge_blocks[0].hidden[0].data(), saved_hidden);
  EXPECT_EQ(ws.d_edge.data(), d_edge);
  EXPECT_EQ(ws.edge_encoder.hidden[0].data(), encoder_hidden);
  GnnWorkspace<double> fresh;
  EXPECT_LT(ad::test::max_rel_diff(reused, all_gradients(small, fresh, dL_dout_small)), 1e-13);
  EXPECT_LT(ad::test::max_rel_diff(small.forward(small.at, ws, ForwardMode::kInference),
                                   small.forward(small.at, fresh, ForwardMode::kInference)),
            1e-13);
}

TEST(Gnn, BackwardNeedsATrainingForwardAndMatchingShapes) {
  const NetworkCase c(5);
  GnnWorkspace<double> ws;
  const Mat<double> dL_dout = Mat<double>::Ones(c.n(), 3);
  const auto node = c.at.view(c.node_slice);
  const auto edge = c.at.view(c.edge_slice);
  EXPECT_THROW(c.gnn.backward(c.at, node, edge, ws, dL_dout, nullptr, nullptr, nullptr), Error);
  c.forward(c.at, ws, ForwardMode::kInference);
  EXPECT_THROW(c.gnn.backward(c.at, node, edge, ws, dL_dout, nullptr, nullptr, nullptr), Error);
  c.forward(c.at, ws, ForwardMode::kTraining);
  EXPECT_THROW(c.gnn.backward(c.at, node, edge, ws, Mat<double>::Ones(c.n(), 2), nullptr, nullptr, nullptr), Error);
  EXPECT_THROW(c.gnn.backward(c.at, node.topRows(c.n() - 1), edge, ws, dL_dout, nullptr, nullptr, nullptr), Error);
  ParamBuffer<double> wrong;
  wrong.add("x", 1, 1);
  EXPECT_THROW(c.gnn.backward(c.at, node, edge, ws, dL_dout, &wrong, nullptr, nullptr), Error);
  Mat<double> out(c.n(), 3);
  EXPECT_THROW(c.gnn.forward(c.at, node, edge.topRows(3), c.in.graph, ws, out), Error);
  EXPECT_THROW(c.gnn.forward(c.at, node.leftCols(5), edge, c.in.graph, ws, out), Error);
  Graph bad = c.in.graph;
  bad.senders[0] = static_cast<std::int32_t>(c.n());
  EXPECT_THROW(c.gnn.forward(c.at, node, edge, bad, ws, out), Error);
  Graph unsorted = c.in.graph;
  std::swap(unsorted.receivers.front(), unsorted.receivers.back());
  EXPECT_THROW(c.gnn.forward(c.at, node, edge, unsorted, ws, out), Error);
}

TEST(Gnn, ConfigurationsAreValidatedAndThePapersRuns) {
  ParamBuffer<float> p;
  GnnConfig bad = GnnConfig::small(19);
  bad.message_passing = 0;
  EXPECT_THROW(Gnn<float>(p, bad), Error);
  EXPECT_THROW(Gnn<float>(p, GnnConfig::small(0)), Error);
  EXPECT_EQ(p.size(), 0);

  const GnnConfig paper = GnnConfig::paper(25);
  EXPECT_EQ(paper.latent, 128);
  EXPECT_EQ(paper.message_passing, 10);
  const Gnn<float> gnn(p, paper);
  std::mt19937_64 rng(1);
  gnn.init(p, rng);
  // Per block: edge MLP 3L L + 2 L^2 + 3 L + 2 L, node MLP 2L L + 2 L^2 + 3 L + 2 L.
  const Index L = 128;
  const Index block = (5 * L * L + 5 * L) + (4 * L * L + 5 * L);
  const Index encoders = (25 * L + 2 * L * L + 5 * L) + (4 * L + 2 * L * L + 5 * L);
  const Index decoder = 2 * L * L + L * 3 + 2 * L + 3;
  EXPECT_EQ(p.size(), encoders + 10 * block + decoder);
  EXPECT_TRUE(p.find("processor/9/edge/linear_0/w").has_value());

  const FeatureBuilder fb(feature_config(true));
  const Inputs in = make_inputs(fb, test::random_history(30, 6, 0.1, 0.3, 1e-3, 2));
  GnnWorkspace<float> ws;
  Mat<float> out(30, 3);
  gnn.forward(p, in.node.cast<float>(), in.edge.cast<float>(), in.graph, ws, out, ForwardMode::kTraining);
  EXPECT_TRUE(out.allFinite());
  ParamBuffer<float> g = p.zeros_like();
  Mat<float> dnode = Mat<float>::Zero(30, fb.node_dim());
  gnn.backward(p, in.node.cast<float>(), in.edge.cast<float>(), ws, Mat<float>::Ones(30, 3), &g, dnode, nullptr);
  EXPECT_GT(g.view("processor/9/node/linear_2/w").cwiseAbs().maxCoeff(), 0.0f);
  EXPECT_GT(dnode.cwiseAbs().maxCoeff(), 0.0f);
}

// Positions -> graph -> features -> network, for one particle order.
Mat<double> simulate(const Gnn<double>& gnn, const ParamBuffer<double>& p, const FeatureBuilder& fb,
                     const std::vector<Positions>& history, const test::SdfSample& s, Graph* graph_out = nullptr) {
  const Graph graph = radius_graph(history.back(), fb.config().radius);
  Mat<double> node(history[0].rows(), fb.node_dim()), edge(graph.num_edges(), kEdgeFeatureDim);
  fb.forward<double>({history, &s.values, &s.gradients, {}}, graph, node, edge);
  GnnWorkspace<double> ws;
  Mat<double> out(node.rows(), 3);
  gnn.forward(p, node, edge, graph, ws, out);
  if (graph_out) *graph_out = graph;
  return out;
}

TEST(Gnn, PermutingParticlesPermutesOutputs) {
  const FeatureBuilder fb(feature_config(true));
  ParamBuffer<double> p;
  const Gnn<double> gnn(p, tiny_config(fb.node_dim()));
  std::mt19937_64 rng(8);
  gnn.init(p, rng);
  const std::vector<Positions> history = test::random_history(50, 6, 0.05, 0.4, 2e-3, 4);
  const test::SdfSample s = test::sphere_sdf(history.back());
  std::vector<Index> perm(50);
  std::iota(perm.begin(), perm.end(), 0);
  std::shuffle(perm.begin(), perm.end(), rng);
  std::vector<Positions> permuted = history;
  test::SdfSample sp = s;
  for (Index i = 0; i < 50; ++i) {
    for (std::size_t k = 0; k < history.size(); ++k) permuted[k].row(i) = history[k].row(perm[static_cast<std::size_t>(i)]);
    sp.values[i] = s.values[perm[static_cast<std::size_t>(i)]];
    sp.gradients.row(i) = s.gradients.row(perm[static_cast<std::size_t>(i)]);
  }
  const Mat<double> out = simulate(gnn, p, fb, history, s);
  const Mat<double> out_perm = simulate(gnn, p, fb, permuted, sp);
  Mat<double> expected(50, 3);
  for (Index i = 0; i < 50; ++i) expected.row(i) = out.row(perm[static_cast<std::size_t>(i)]);
  EXPECT_LT(ad::test::max_rel_diff(out_perm, expected), 1e-12);
  EXPECT_GT(ad::test::max_rel_diff(out_perm, out), 1e-3);  // the permutation did move rows
}

TEST(Gnn, TranslationInvariantWithoutWallFeatures) {
  for (const bool walls : {false, true}) {
    SCOPED_TRACE(walls);
    const FeatureBuilder fb(feature_config(walls));
    ParamBuffer<double> p;
    const Gnn<double> gnn(p, tiny_config(fb.node_dim()));
    std::mt19937_64 rng(9);
    gnn.init(p, rng);
    const std::vector<Positions> history = test::random_history(50, 6, 0.05, 0.4, 2e-3, 6);
    std::vector<Positions> shifted = history;
    for (Positions& h : shifted) h.rowwise() += Eigen::RowVector3d(0.3, -0.2, 0.1);
    const test::SdfSample s = test::sphere_sdf(history.back());  // the surface moves along
    Graph g, g_shifted;
    const Mat<double> out = simulate(gnn, p, fb, history, s, &g);
    const Mat<double> out_shifted = simulate(gnn, p, fb, shifted, s, &g_shifted);
    ASSERT_EQ(g, g_shifted);
    if (walls) {
      EXPECT_GT(ad::test::max_rel_diff(out_shifted, out), 1e-3);  // the walls do see the shift
    } else {
      EXPECT_LT(ad::test::max_rel_diff(out_shifted, out), 1e-9);
    }
  }
}

TEST(Gnn, FloatAndDoubleForwardsAgreeOnTheBenchmarkScene) {
  FeatureConfig fc;
  fc.radius = test::kLatticeRadius;
  fc.vel_std = Eigen::Vector3d::Constant(1e-3);
  const FeatureBuilder fb(fc);
  const std::vector<Positions> history = test::lattice_history();
  const Inputs in = make_inputs(fb, history);
  ASSERT_EQ(in.graph.num_edges(), 37 * 37 * 37);
  ParamBuffer<float> pf;
  const Gnn<float> gf(pf, GnnConfig::small(fb.node_dim()));
  std::mt19937_64 rng(12);
  gf.init(pf, rng);
  ParamBuffer<double> pd;
  const Gnn<double> gd(pd, GnnConfig::small(fb.node_dim()));
  ASSERT_TRUE(pd.same_layout(pf.cast<double>()));
  pd = pf.cast<double>();

  const test::SdfSample s = test::sphere_sdf(history.back());
  Mat<float> node_f(in.node.rows(), fb.node_dim()), edge_f(in.edge.rows(), kEdgeFeatureDim);
  fb.forward<float>({history, &s.values, &s.gradients, {}}, in.graph, node_f, edge_f);
  GnnWorkspace<float> wf;
  GnnWorkspace<double> wd;
  Mat<float> out_f(in.node.rows(), 3);
  Mat<double> out_d(in.node.rows(), 3);
  gf.forward(pf, node_f, edge_f, in.graph, wf, out_f);
  gd.forward(pd, in.node, in.edge, in.graph, wd, out_d);
  EXPECT_LT(ad::test::max_rel_diff(out_f.cast<double>(), out_d), 1e-4);
}

TEST(ForwardMode, HasNames) {
  EXPECT_EQ(to_string(ForwardMode::kInference), "inference");
  EXPECT_EQ(to_string(ForwardMode::kTraining), "training");
}

}  // namespace
}  // namespace surfsup::model
