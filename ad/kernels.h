#pragma once
// Internal helpers of the ad/ ops: shape checks, OpenMP row loops, deterministic row reductions.
// Not part of the public API; included by the ops' .cpp files.
#include <algorithm>
#include <string_view>

#include "ad/row_index.h"
#include "ad/types.h"
#include "core/error.h"

namespace surfsup::ad::detail {

// Row loops run on OpenMP threads only when there is this much work (scalars touched); below it
// the thread start-up costs more than it saves.
inline constexpr Index kParallelMinWork = Index{1} << 15;
// Row reductions sum fixed chunks of this many rows, then the chunks in order: the result depends
// on the row count only, never on the thread count.
inline constexpr Index kReduceChunkRows = 256;

template <class M>
void check_shape(std::string_view op, std::string_view what, const M& m, Index rows, Index cols) {
  if (m.rows() != rows || m.cols() != cols) {
    fail("{}: {} is {}x{}, expected {}x{}", op, what, m.rows(), m.cols(), rows, cols);
  }
}

// f(i) for i in [0, n); rows are independent. work = scalars touched per row times n.
template <class F>
void for_each_row(Index n, Index cols, F&& f) {
#pragma omp parallel for schedule(static) if (n * cols >= kParallelMinWork)
  for (Index i = 0; i < n; ++i) f(i);
}

// m = 0, rows in parallel (Eigen's setZero, and the zeroing inside a GEMM "=", are serial).
template <class T>
void set_zero(MatRef<T> m) {
  for_each_row(m.rows(), m.cols(), [&](Index i) { m.row(i).setZero(); });
}

// out (1 x width) += sum over the n rows of the contributions f adds: f(r0, r1, acc) adds rows
// [r0, r1) into acc (1 x width, zeroed by the caller of f). Chunks are summed in a fixed order.
template <class T, class F>
void reduce_rows(Index n, Index width, F&& f, MatRef<T> out) {
  const Index n_chunks = (n + kReduceChunkRows - 1) / kReduceChunkRows;
  Mat<T> partial = Mat<T>::Zero(n_chunks, width);
#pragma omp parallel for schedule(static) if (n * width >= kParallelMinWork)
  for (Index c = 0; c < n_chunks; ++c) {
    const Index r0 = c * kReduceChunkRows;
    const Index r1 = std::min(n, r0 + kReduceChunkRows);
    f(r0, r1, partial.row(c));
  }
  for (Index c = 0; c < n_chunks; ++c) out.row(0) += partial.row(c);
}

// out.row(r) += x.row(e) for every item e with idx[e] == r, in ascending e (the CSR order), after
// zeroing out.row(r) if kOverwrite: one target row per thread, so the sums are bitwise those of
// the serial loop over e.
template <bool kOverwrite, class T>
void add_rows_by_csr(ConstMatRef<T> x, const RowIndex& idx, MatRef<T> out) {
  const std::span<const std::int32_t> offsets = idx.offsets();
  const std::span<const std::int32_t> order = idx.order();
  const Index per_row = idx.n_rows() > 0 ? idx.size() / idx.n_rows() + 1 : 1;
  for_each_row(idx.n_rows(), per_row * x.cols(), [&](Index r) {
    auto out_r = out.row(r);
    if constexpr (kOverwrite) out_r.setZero();
    const auto r0 = static_cast<std::size_t>(offsets[static_cast<std::size_t>(r)]);
    const auto r1 = static_cast<std::size_t>(offsets[static_cast<std::size_t>(r) + 1]);
    for (std::size_t k = r0; k < r1; ++k) out_r += x.row(order[k]);
  });
}

}  // namespace surfsup::ad::detail
