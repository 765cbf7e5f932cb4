#include "ad/mlp.h"

#include <gtest/gtest.h>

#include "ad/concat.h"
#include "ad/gather.h"
#include "ad/layer_norm.h"
#include "ad/linear.h"
#include "ad/relu.h"
#include "core/error.h"
#include "tests/ad/expect_vjp.h"

namespace surfsup::ad {
namespace {

using test::as_mat;
using test::flat;

constexpr Index kN = 4, kIn = 3, kOut = 4;

// Hidden widths differ so that a transposed weight cannot go unnoticed.
MlpConfig small_config(bool layer_norm) { return MlpConfig{kIn, {5, 6}, kOut, layer_norm}; }

// x and the MLP's parameters in one buffer: every slice gets a gradient check.
struct MlpCase {
  ParamBuffer<double> at;
  Index x;
  Mlp<double> mlp;
  explicit MlpCase(bool layer_norm) : x(at.add("x", kN, kIn)), mlp(at, "mlp", small_config(layer_norm)) {
    std::mt19937_64 rng(31);
    test::fill_random(at, rng);  // random biases and gains too, not just the init
  }
  Eigen::VectorXd f(const ParamBuffer<double>& p) const {
    MlpWorkspace<double> ws;
    Mat<double> y(kN, kOut);
    mlp.forward(p, p.view(x), ws, y);
    return flat(y);
  }
  void vjp(const ParamBuffer<double>& p, const Eigen::VectorXd& dy, ParamBuffer<double>& g) const {
    MlpWorkspace<double> ws;
    Mat<double> y(kN, kOut);
    mlp.forward(p, p.view(x), ws, y);
    mlp.vjp(p, p.view(x), ws, as_mat(dy, kN, kOut), g.view(x), &g);
  }
};

// The same MLP written out with the ops, as a reference for the forward.
Mat<double> reference_forward(const MlpCase& c) {
  const ParamBuffer<double>& p = c.at;
  Mat<double> h = p.view(c.x);
  for (Index k = 0; k < c.mlp.num_layers(); ++k) {
    Mat<double> z(h.rows(), p.view(c.mlp.weight_slice(k)).cols());
    linear_forward<double>(h, p.view(c.mlp.weight_slice(k)), p.view(c.mlp.bias_slice(k)), z);
    if (k + 1 < c.mlp.num_layers()) relu_forward<double>(z, z);
    h = z;
  }
  if (c.mlp.config().layer_norm) {
    LayerNormSaved<double> saved;
    layer_norm_forward<double>(h, p.view(c.mlp.norm_gain_slice()), p.view(c.mlp.norm_bias_slice()), h, saved);
  }
  return h;
}

// Smallest |pre-activation| of the hidden layers: the finite-difference steps must not cross a kink.
double min_abs_preactivation(const MlpCase& c) {
  const ParamBuffer<double>& p = c.at;
  Mat<double> h = p.view(c.x);
  double min_abs = 1e300;
  for (Index k = 0; k + 1 < c.mlp.num_layers(); ++k) {
    Mat<double> z(h.rows(), p.view(c.mlp.weight_slice(k)).cols());
    linear_forward<double>(h, p.view(c.mlp.weight_slice(k)), p.view(c.mlp.bias_slice(k)), z);
    min_abs = std::min(min_abs, z.cwiseAbs().minCoeff());
    relu_forward<double>(z, z);
    h = z;
  }
  return min_abs;
}

class MlpTest : public ::testing::TestWithParam<bool> {};

TEST_P(MlpTest, ForwardComposesLinearReluAndLayerNorm) {
  const MlpCase c(GetParam());
  EXPECT_LT(test::max_rel_diff(c.f(c.at), flat(reference_forward(c))), 1e-14);
}

TEST_P(MlpTest, GradientsOfInputAndParametersMatchFiniteDifferences) {
  const MlpCase c(GetParam());
  ASSERT_GT(min_abs_preactivation(c), 1e-2) << "test point too close to a ReLU kink";
  test::expect_vjp_matches_fd(
      c.at, [&](const ParamBuffer<double>& p) { return c.f(p); },
      [&](const ParamBuffer<double>& p, const Eigen::VectorXd& dy, ParamBuffer<double>& g) { c.vjp(p, dy, g); });
}

TEST_P(MlpTest, VjpAddsIntoGradients) {
  const MlpCase c(GetParam());
  test::expect_vjp_adds(c.at, kN * kOut,
                        [&](const ParamBuffer<double>& p, const Eigen::VectorXd& dy, ParamBuffer<double>& g) {
                          c.vjp(p, dy, g);
                        });
}

TEST_P(MlpTest, FloatAndDoubleForwardAgree) {
  const MlpCase c(GetParam());
  ParamBuffer<float> pf;
  const Index xf = pf.add("x", kN, kIn);
  const Mlp<float> mlp_f(pf, "mlp", small_config(GetParam()));
  ASSERT_EQ(pf.slices(), c.at.slices());
  pf.values() = c.at.values().cast<float>();
  MlpWorkspace<float> ws;
  Mat<float> yf(kN, kOut);
  mlp_f.forward(pf, pf.view(xf), ws, yf);
  EXPECT_LT(test::max_rel_diff(flat(yf.cast<double>()), c.f(c.at)), 1e-5);
}

INSTANTIATE_TEST_SUITE_P(OutputLayerNorm, MlpTest, ::testing::Bool(),
                         [](const ::testing::TestParamInfo<bool>& info) {
                           return info.param ? "WithLayerNorm" : "WithoutLayerNorm";
                         });

TEST(Mlp, SlicesAreNamedPerLayer) {
  ParamBuffer<float> p;
  const Mlp<float> mlp(p, "edge", MlpConfig::make(7, 16, 8));
  EXPECT_EQ(mlp.config().hidden, (std::vector<Index>{16, 16}));
  EXPECT_EQ(mlp.num_layers(), 3);
  EXPECT_EQ(p.slice(p.index_of("edge/linear_0/w")).rows, 7);
  EXPECT_EQ(p.slice(p.index_of("edge/linear_1/w")).cols, 16);
  EXPECT_EQ(p.slice(p.index_of("edge/linear_2/w")).cols, 8);
  EXPECT_EQ(p.slice(p.index_of("edge/linear_2/b")).cols, 8);
  EXPECT_EQ(p.slice(p.index_of("edge/layer_norm/gain")).cols, 8);
  EXPECT_EQ(p.index_of("edge/layer_norm/bias"), mlp.norm_bias_slice());
  EXPECT_EQ(p.size(), 7 * 16 + 16 + 16 * 16 + 16 + 16 * 8 + 8 + 8 + 8);
  EXPECT_THROW(Mlp<float>(p, "edge", MlpConfig::make(7, 16, 8)), Error);  // names taken
  EXPECT_THROW(Mlp<float>(p, "bad", MlpConfig{7, {}, 8, true}), Error);
}

TEST(Mlp, InitGivesUnitGainZeroBiasesAndBoundedWeights) {
  ParamBuffer<float> p;
  const Mlp<float> mlp(p, "m", MlpConfig::make(10, 32, 4));
  std::mt19937_64 rng(1);
  mlp.init(p, rng);
  EXPECT_EQ(p.view(mlp.norm_gain_slice()), Mat<float>::Ones(1, 4));
  EXPECT_EQ(p.view(mlp.bias_slice(0)).cwiseAbs().maxCoeff(), 0.0f);
  EXPECT_LE(p.view(mlp.weight_slice(0)).cwiseAbs().maxCoeff(), std::sqrt(6.0f / 10.0f));
  EXPECT_GT(p.view(mlp.weight_slice(0)).cwiseAbs().maxCoeff(), 0.0f);
  EXPECT_LE(p.view(mlp.weight_slice(2)).cwiseAbs().maxCoeff(), std::sqrt(6.0f / 36.0f));
}

TEST(Mlp, WorkspaceIsReusedWithoutReallocation) {
  const MlpCase c(true);
  MlpWorkspace<double> ws;
  Mat<double> y1(kN, kOut), y2(kN, kOut);
  c.mlp.forward(c.at, c.at.view(c.x), ws, y1);
  const double* hidden = ws.hidden[1].data();
  const double* pre_norm = ws.out_pre_norm.data();
  c.mlp.forward(c.at, c.at.view(c.x), ws, y2);
  EXPECT_EQ(ws.hidden[1].data(), hidden);
  EXPECT_EQ(ws.out_pre_norm.data(), pre_norm);
  EXPECT_EQ(y1, y2);
  // A different row count resizes, and the results do not depend on the workspace's history.
  Mat<double> x_small = c.at.view(c.x).topRows(2);
  Mat<double> y_small(2, kOut);
  c.mlp.forward(c.at, x_small, ws, y_small);
  EXPECT_EQ(y_small, y1.topRows(2));
}

TEST(Mlp, VjpWithoutGradientBufferStillGivesInputGradient) {
  const MlpCase c(true);
  std::mt19937_64 rng(2);
  const Mat<double> dy = test::random_mat<double>(kN, kOut, rng);
  MlpWorkspace<double> ws;
  Mat<double> y(kN, kOut);
  c.mlp.forward(c.at, c.at.view(c.x), ws, y);
  ParamBuffer<double> g = c.at.zeros_like();
  c.mlp.vjp(c.at, c.at.view(c.x), ws, dy, g.view(c.x), &g);
  Mat<double> dx = Mat<double>::Zero(kN, kIn);
  c.mlp.vjp(c.at, c.at.view(c.x), ws, dy, dx, nullptr);
  EXPECT_EQ(dx, g.view(c.x));
}

// The GNS edge-MLP trick (DESIGN.md, model/): with x = [e | v[r] | v[s]],
// x W_0 = e W_e + gather(v W_r, r) + gather(v W_s, s), W_0 = [W_e; W_r; W_s] by rows. The tail
// entry points give the same output and gradients as the MLP on the concatenated input.
TEST(Mlp, SplitFirstLayerMatchesConcatenatedInput) {
  constexpr Index kEdges = 7, kNodes = 4, kDe = 2, kDv = 3;
  const RowIndex receivers(std::vector<std::int32_t>{0, 1, 1, 2, 3, 3, 0}, kNodes);
  const RowIndex senders(std::vector<std::int32_t>{1, 0, 2, 3, 2, 0, 3}, kNodes);
  ParamBuffer<double> p;
  const Mlp<double> mlp(p, "edge", MlpConfig{kDe + 2 * kDv, {5, 6}, 4, true});
  std::mt19937_64 rng(3);
  test::fill_random(p, rng);
  const Mat<double> e = test::random_mat<double>(kEdges, kDe, rng);
  const Mat<double> v = test::random_mat<double>(kNodes, kDv, rng);
  const Mat<double> dy = test::random_mat<double>(kEdges, 4, rng);
  const auto w0 = p.view(mlp.weight_slice(0));
  const auto b0 = p.view(mlp.bias_slice(0));

  // Reference: gather, concatenate, run the whole MLP; back through concat and gather.
  Mat<double> vr(kEdges, kDv), vs(kEdges, kDv), x(kEdges, kDe + 2 * kDv);
  gather_forward<double>(v, receivers, vr);
  gather_forward<double>(v, senders, vs);
  concat_forward<double>({e, vr, vs}, x);
  MlpWorkspace<double> ws_ref;
  Mat<double> y_ref(kEdges, 4);
  mlp.forward(p, x, ws_ref, y_ref);
  ParamBuffer<double> g_ref = p.zeros_like();
  Mat<double> dx = Mat<double>::Zero(kEdges, kDe + 2 * kDv);
  mlp.vjp(p, x, ws_ref, dy, dx, &g_ref);
  Mat<double> de_ref = Mat<double>::Zero(kEdges, kDe), dvr = Mat<double>::Zero(kEdges, kDv),
              dvs = Mat<double>::Zero(kEdges, kDv), dv_ref = Mat<double>::Zero(kNodes, kDv);
  concat_vjp<double>(dx, {de_ref, dvr, dvs});
  gather_vjp<double>(dvr, receivers, dv_ref);
  gather_vjp<double>(dvs, senders, dv_ref);

  // Split: per-node products, gathered onto edges, summed into z_0.
  MlpWorkspace<double> ws;
  mlp.prepare(ws, kEdges);
  Mat<double> pr(kNodes, 5), ps(kNodes, 5), gathered(kEdges, 5);
  const Mat<double> no_bias;
  linear_forward<double>(e, w0.topRows(kDe), b0, ws.hidden[0]);
  linear_forward<double>(v, w0.middleRows(kDe, kDv), no_bias, pr);
  linear_forward<double>(v, w0.bottomRows(kDv), no_bias, ps);
  gather_forward<double>(pr, receivers, gathered);
  ws.hidden[0] += gathered;
  gather_forward<double>(ps, senders, gathered);
  ws.hidden[0] += gathered;
  Mat<double> y(kEdges, 4);
  mlp.forward_tail(p, ws, y);
  EXPECT_LT(test::max_rel_diff(y, y_ref), 1e-14);

  ParamBuffer<double> g = p.zeros_like();
  const RowBuffer<double>& dz0 = mlp.vjp_tail(p, ws, dy, &g);
  auto dw0 = g.view(mlp.weight_slice(0));
  Mat<double> de = Mat<double>::Zero(kEdges, kDe), dv = Mat<double>::Zero(kNodes, kDv);
  Mat<double> dpr = Mat<double>::Zero(kNodes, 5), dps = Mat<double>::Zero(kNodes, 5);
  linear_vjp<double>(e, w0.topRows(kDe), dz0, de, dw0.topRows(kDe), g.view(mlp.bias_slice(0)));
  gather_vjp<double>(dz0, receivers, dpr);
  gather_vjp<double>(dz0, senders, dps);
  linear_vjp<double>(v, w0.middleRows(kDe, kDv), dpr, dv, dw0.middleRows(kDe, kDv), nullptr);
  linear_vjp<double>(v, w0.bottomRows(kDv), dps, dv, dw0.bottomRows(kDv), nullptr);
  EXPECT_LT(test::max_rel_diff(g.values(), g_ref.values()), 1e-13);
  EXPECT_LT(test::max_rel_diff(de, de_ref), 1e-13);
  EXPECT_LT(test::max_rel_diff(dv, dv_ref), 1e-13);
}

}  // namespace
}  // namespace surfsup::ad
