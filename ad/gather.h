#pragma once
// gather: y.row(e) = x.row(idx[e]) — rows by index (e.g. node latents to edges by sender or
// receiver). x: n_rows x c, y: m x c, idx from a RowIndex (not differentiable).
// Its VJP is scatter_add: dL_dx.row(r) += sum over e with idx[e] == r of dL_dy.row(e).
#include "ad/row_index.h"
#include "ad/types.h"

namespace surfsup::ad {

// Overwrites y. Parallel over items.
template <class T>
void gather_forward(ConstMatRef<T> x, const RowIndex& idx, MatRef<T> y);

// Adds into dL_dx (n_rows x c). Parallel over target rows through the CSR: deterministic.
template <class T>
void gather_vjp(ConstMatRef<T> dL_dy, const RowIndex& idx, MatRef<T> dL_dx);

}  // namespace surfsup::ad
