#include <omp.h>

#include <algorithm>
#include <vector>

#include <gtest/gtest.h>

#include "ad/gather.h"
#include "ad/row_index.h"
#include "ad/scatter_add.h"
#include "core/error.h"
#include "tests/ad/expect_vjp.h"

namespace surfsup::ad {
namespace {

using test::as_mat;
using test::flat;

constexpr Index kNodes = 5, kCols = 3;
// Edges by receiver: node 3 gets none, node 1 three (one repeated), in scrambled order.
const std::vector<std::int32_t> kIdx = {1, 4, 0, 1, 2, 4, 1, 0};
const Index kEdges = static_cast<Index>(kIdx.size());

TEST(RowIndex, CsrListsEachRowsItemsInAscendingOrder) {
  const RowIndex idx(kIdx, kNodes);
  EXPECT_EQ(idx.size(), kEdges);
  EXPECT_EQ(idx.n_rows(), kNodes);
  const std::vector<std::int32_t> offsets(idx.offsets().begin(), idx.offsets().end());
  const std::vector<std::int32_t> order(idx.order().begin(), idx.order().end());
  EXPECT_EQ(offsets, (std::vector<std::int32_t>{0, 2, 5, 6, 6, 8}));
  EXPECT_EQ(order, (std::vector<std::int32_t>{2, 7, 0, 3, 6, 4, 1, 5}));
}

TEST(RowIndex, AssignEqualsConstructionAndReusesStorage) {
  RowIndex idx(kIdx, kNodes);
  const std::int32_t* order_storage = idx.order().data();
  // A smaller index into the same object: same content as a fresh one, no new storage.
  const std::vector<std::int32_t> smaller = {3, 0, 3, 1};
  idx.assign(smaller, 4);
  const RowIndex fresh(smaller, 4);
  EXPECT_EQ(idx.n_rows(), 4);
  EXPECT_TRUE(std::ranges::equal(idx.indices(), fresh.indices()));
  EXPECT_TRUE(std::ranges::equal(idx.offsets(), fresh.offsets()));
  EXPECT_TRUE(std::ranges::equal(idx.order(), fresh.order()));
  EXPECT_EQ(idx.order().data(), order_storage);
  // A bad index throws and leaves it empty rather than half built.
  EXPECT_THROW(idx.assign(std::vector<std::int32_t>{0, 9}, 4), Error);
  EXPECT_EQ(idx.size(), 0);
  EXPECT_EQ(idx.n_rows(), 0);
}

TEST(RowIndex, RejectsIndicesOutsideTheTable) {
  EXPECT_THROW(RowIndex(std::vector<std::int32_t>{0, 5}, 5), Error);
  EXPECT_THROW(RowIndex(std::vector<std::int32_t>{-1}, 5), Error);
}

TEST(Gather, ForwardCopiesIndexedRows) {
  const RowIndex idx(kIdx, kNodes);
  std::mt19937_64 rng(1);
  const Mat<double> x = test::random_mat<double>(kNodes, kCols, rng);
  Mat<double> y(kEdges, kCols);
  gather_forward<double>(x, idx, y);
  for (Index e = 0; e < kEdges; ++e) EXPECT_EQ(y.row(e), x.row(kIdx[static_cast<std::size_t>(e)]));
}

TEST(Gather, GradientMatchesFiniteDifferences) {
  const RowIndex idx(kIdx, kNodes);
  ParamBuffer<double> at;
  const Index x = at.add("x", kNodes, kCols);
  std::mt19937_64 rng(2);
  test::fill_random(at, rng);
  const auto f = [&](const ParamBuffer<double>& p) {
    Mat<double> y(kEdges, kCols);
    gather_forward<double>(p.view(x), idx, y);
    return flat(y);
  };
  const auto vjp = [&](const ParamBuffer<double>&, const Eigen::VectorXd& dy, ParamBuffer<double>& g) {
    gather_vjp<double>(as_mat(dy, kEdges, kCols), idx, g.view(x));
  };
  test::expect_vjp_matches_fd(at, f, vjp);
  test::expect_vjp_adds(at, kEdges * kCols, vjp);
}

TEST(ScatterAdd, ForwardSumsRowsIntoTargetsAndZeroesTheRest) {
  const RowIndex idx(kIdx, kNodes);
  std::mt19937_64 rng(3);
  const Mat<double> x = test::random_mat<double>(kEdges, kCols, rng);
  Mat<double> y = Mat<double>::Constant(kNodes, kCols, 99.0);  // overwritten
  scatter_add_forward<double>(x, idx, y);
  Mat<double> expected = Mat<double>::Zero(kNodes, kCols);
  for (Index e = 0; e < kEdges; ++e) expected.row(kIdx[static_cast<std::size_t>(e)]) += x.row(e);
  EXPECT_EQ(y, expected);
  EXPECT_EQ(y.row(3).cwiseAbs().maxCoeff(), 0.0);
}

TEST(ScatterAdd, GradientMatchesFiniteDifferences) {
  const RowIndex idx(kIdx, kNodes);
  ParamBuffer<double> at;
  const Index x = at.add("x", kEdges, kCols);
  std::mt19937_64 rng(4);
  test::fill_random(at, rng);
  const auto f = [&](const ParamBuffer<double>& p) {
    Mat<double> y(kNodes, kCols);
    scatter_add_forward<double>(p.view(x), idx, y);
    return flat(y);
  };
  const auto vjp = [&](const ParamBuffer<double>&, const Eigen::VectorXd& dy, ParamBuffer<double>& g) {
    scatter_add_vjp<double>(as_mat(dy, kNodes, kCols), idx, g.view(x));
  };
  test::expect_vjp_matches_fd(at, f, vjp);
  test::expect_vjp_adds(at, kNodes * kCols, vjp);
}

TEST(GatherScatter, ScatterAddIsTheAdjointOfGather) {
  // <scatter_add(y), x> == <y, gather(x)> for any x (nodes) and y (edges).
  const RowIndex idx(kIdx, kNodes);
  std::mt19937_64 rng(5);
  const Mat<double> x = test::random_mat<double>(kNodes, kCols, rng);
  const Mat<double> y = test::random_mat<double>(kEdges, kCols, rng);
  Mat<double> gx(kEdges, kCols);
  gather_forward<double>(x, idx, gx);
  Mat<double> sy(kNodes, kCols);
  scatter_add_forward<double>(y, idx, sy);
  const double lhs = (sy.array() * x.array()).sum();
  const double rhs = (y.array() * gx.array()).sum();
  EXPECT_NEAR(lhs, rhs, 1e-13 * std::abs(rhs));
  ASSERT_GT(std::abs(rhs), 0.1);
}

TEST(ScatterAdd, ResultIsBitwiseIndependentOfThreadCount) {
  // Large enough for the parallel path; the float sums must equal the serial loop over edges.
  constexpr Index kManyNodes = 2000, kWide = 32;
  std::mt19937_64 rng(6);
  std::uniform_int_distribution<std::int32_t> node(0, kManyNodes - 1);
  std::vector<std::int32_t> receivers(20000);
  for (std::int32_t& r : receivers) r = node(rng);
  const RowIndex idx(receivers, kManyNodes);
  const Mat<float> x = test::random_mat<float>(static_cast<Index>(receivers.size()), kWide, rng);

  Mat<float> serial = Mat<float>::Zero(kManyNodes, kWide);
  for (std::size_t e = 0; e < receivers.size(); ++e) serial.row(receivers[e]) += x.row(static_cast<Index>(e));

  const int threads = omp_get_max_threads();
  Mat<float> y1(kManyNodes, kWide), y4(kManyNodes, kWide), g1 = serial, g4 = serial;
  omp_set_num_threads(1);
  scatter_add_forward<float>(x, idx, y1);
  gather_vjp<float>(x, idx, g1);
  omp_set_num_threads(4);
  scatter_add_forward<float>(x, idx, y4);
  gather_vjp<float>(x, idx, g4);
  omp_set_num_threads(threads);
  EXPECT_EQ(y1, serial);
  EXPECT_EQ(y4, serial);
  Mat<float> serial_added = serial;  // gather_vjp adds, in the same order
  for (std::size_t e = 0; e < receivers.size(); ++e) serial_added.row(receivers[e]) += x.row(static_cast<Index>(e));
  EXPECT_EQ(g1, serial_added);
  EXPECT_EQ(g4, serial_added);
}

}  // namespace
}  // namespace surfsup::ad
