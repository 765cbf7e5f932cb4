// The paper's configuration (L = 128, M = 10) on the benchmark scene: slow (a double forward of
// ~60 GFLOP), so it runs under the "slow" label.
#include <gtest/gtest.h>

#include "model/gnn.h"
#include "tests/ad/expect_vjp.h"
#include "tests/model/scenes.h"

namespace surfsup::model {
namespace {

using ad::Mat;

TEST(GnnPaper, FloatAndDoubleForwardsAgreeOnTheBenchmarkScene) {
  FeatureConfig fc;
  fc.radius = test::kLatticeRadius;
  fc.vel_std = Eigen::Vector3d::Constant(1e-3);
  const FeatureBuilder fb(fc);
  const std::vector<Positions> history = test::lattice_history();
  const Graph graph = radius_graph(history.back(), fc.radius);
  const test::SdfSample s = test::sphere_sdf(history.back());
  const Eigen::Index n = history[0].rows();

  ad::ParamBuffer<float> pf;
  const Gnn<float> gf(pf, GnnConfig::paper(fb.node_dim()));
  std::mt19937_64 rng(12);
  gf.init(pf, rng);
  ad::ParamBuffer<double> pd;
  const Gnn<double> gd(pd, GnnConfig::paper(fb.node_dim()));
  pd = pf.cast<double>();

  Mat<float> node_f(n, fb.node_dim()), edge_f(graph.num_edges(), kEdgeFeatureDim);
  Mat<double> node_d(n, fb.node_dim()), edge_d(graph.num_edges(), kEdgeFeatureDim);
  fb.forward<float>({history, &s.values, &s.gradients, {}}, graph, node_f, edge_f);
  fb.forward<double>({history, &s.values, &s.gradients, {}}, graph, node_d, edge_d);
  GnnWorkspace<float> wf;
  GnnWorkspace<double> wd;
  Mat<float> out_f(n, 3);
  Mat<double> out_d(n, 3);
  gf.forward(pf, node_f, edge_f, graph, wf, out_f);
  gd.forward(pd, node_d, edge_d, graph, wd, out_d);
  EXPECT_LT(ad::test::max_rel_diff(out_f.cast<double>(), out_d), 1e-4);
}

}  // namespace
}  // namespace surfsup::model
