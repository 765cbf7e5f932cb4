#pragma once
// linear: y = x W + b.
//   x: n x in, W: in x out, b: 1 x out (or empty, 0 x 0, for no bias), y: n x out.
// The VJP is three products: dL_dx += dL_dy W^T, dL_dW += x^T dL_dy, dL_db += colsum(dL_dy).
#include "ad/types.h"

namespace surfsup::ad {

// Overwrites y. y must not alias x or w. Throws Error on mismatched shapes.
template <class T>
void linear_forward(ConstMatRef<T> x, ConstMatRef<T> w, ConstMatRef<T> b, MatRef<T> y);

// Adds into whichever of dL_dx (n x in), dL_dw (in x out), dL_db (1 x out) is given; a null one
// is skipped (so is its product). Needs no saved state beyond the forward's inputs x and w.
// colsum is reduced in fixed row chunks (deterministic for any thread count).
template <class T>
void linear_vjp(ConstMatRef<T> x, ConstMatRef<T> w, ConstMatRef<T> dL_dy, OptMatRef<T> dL_dx,
                OptMatRef<T> dL_dw, OptMatRef<T> dL_db);

}  // namespace surfsup::ad
