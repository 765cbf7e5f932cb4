#pragma once
// relu: y = max(x, 0), elementwise. The forward's output is all the VJP needs (y > 0 iff x > 0);
// the derivative at x = 0 is taken as 0.
#include "ad/types.h"

namespace surfsup::ad {

// Overwrites y (same shape as x). y may be x itself (in place).
template <class T>
void relu_forward(ConstMatRef<T> x, MatRef<T> y);

// dL_dx += dL_dy where y > 0. y is the forward's output.
template <class T>
void relu_vjp(ConstMatRef<T> y, ConstMatRef<T> dL_dy, MatRef<T> dL_dx);

// The VJP in place, for callers that own the gradient buffer (the MLP): g = 0 where y <= 0.
// g holds dL/dy on entry and dL/dx on return.
template <class T>
void relu_vjp_in_place(ConstMatRef<T> y, MatRef<T> g);

}  // namespace surfsup::ad
