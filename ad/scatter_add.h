#pragma once
// scatter_add: y.row(r) = sum over e with idx[e] == r of x.row(e) — the adjoint of gather, and the
// message aggregation (edges summed into their receivers). x: m x c, y: n_rows x c; rows no item
// lands on are zero. Each output row sums its items in ascending e (RowIndex's CSR), one row per
// thread: the result is bitwise independent of the thread count.
// Its VJP is gather: dL_dx.row(e) += dL_dy.row(idx[e]).
#include "ad/row_index.h"
#include "ad/types.h"

namespace surfsup::ad {

// Overwrites y.
template <class T>
void scatter_add_forward(ConstMatRef<T> x, const RowIndex& idx, MatRef<T> y);

// Adds into dL_dx (m x c). Parallel over items.
template <class T>
void scatter_add_vjp(ConstMatRef<T> dL_dy, const RowIndex& idx, MatRef<T> dL_dx);

}  // namespace surfsup::ad
