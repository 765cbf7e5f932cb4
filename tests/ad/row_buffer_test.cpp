#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "ad/row_buffer.h"
#include "ad/types.h"

namespace surfsup::ad {
namespace {

TEST(RowBuffer, ShrinkingAndRegrowingWithinCapacityKeepsTheAllocation) {
  RowBuffer<float> b(100, 8);
  const float* storage = b.data();
  const Index capacity = b.capacity();
  EXPECT_GE(capacity, 800);
  for (const Index rows : {90, 100, 3, 0, 97}) {
    b.resize(rows, 8);
    EXPECT_EQ(b.rows(), rows);
    EXPECT_EQ(b.cols(), 8);
    EXPECT_EQ(b.capacity(), capacity);
    if (rows > 0) {
      EXPECT_EQ(b.data(), storage);
    }
  }
  // Past the capacity it grows, with headroom, and the old allocation is released.
  b.resize(200, 8);
  EXPECT_GE(b.capacity(), 1600);
  EXPECT_EQ(b.rows(), 200);
}

TEST(RowBuffer, IsAContiguousRowMajorMatrixThatBindsToRefs) {
  RowBuffer<double> b;
  b.setZero(3, 2);
  EXPECT_EQ(b, Mat<double>::Zero(3, 2));
  b.row(1) << 1.0, 2.0;
  const auto sum_rows = [](ConstMatRef<double> x) { return x.sum(); };
  const auto fill = [](MatRef<double> y) { y.setConstant(5.0); };
  EXPECT_DOUBLE_EQ(sum_rows(b), 3.0);
  EXPECT_EQ(b.data() + 2, &b(1, 0));  // row-major, no padding
  fill(b.middleRows(2, 1));
  EXPECT_EQ(b(2, 1), 5.0);
  b = Mat<double>::Ones(3, 2);
  EXPECT_EQ(b, Mat<double>::Ones(3, 2));
}

TEST(RowBuffer, CopiesOwnTheirValuesAndMovesTakeTheStorage) {
  RowBuffer<double> a(2, 2);
  a << 1, 2, 3, 4;
  RowBuffer<double> copy = a;
  EXPECT_NE(copy.data(), a.data());
  EXPECT_EQ(copy, a);
  copy(0, 0) = 9;
  EXPECT_EQ(a(0, 0), 1);
  const double* storage = a.data();
  RowBuffer<double> moved = std::move(a);
  EXPECT_EQ(moved.data(), storage);
  EXPECT_EQ(moved(1, 1), 4);
  // In a vector that reallocates, every element still views its own storage.
  std::vector<RowBuffer<double>> v;
  for (int i = 0; i < 20; ++i) {
    v.emplace_back(1, 1);
    v.back()(0, 0) = i;
  }
  for (int i = 0; i < 20; ++i) EXPECT_EQ(v[static_cast<std::size_t>(i)](0, 0), i);
}

}  // namespace
}  // namespace surfsup::ad
