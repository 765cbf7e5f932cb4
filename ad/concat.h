#pragma once
// concat / split along columns (features): y = [x_0 | x_1 | ...], every part with y's row count,
// part widths summing to y's columns. split is concat's inverse; each op's VJP is the other one,
// adding. Output lists are spans of MatRef views: writing goes through a copy of each view, so a
// const span (e.g. from a braced list) still writes into the matrices it names.
// A part often needs no copy at all: a column block of a row-major Mat binds to ConstMatRef.
#include <initializer_list>
#include <span>

#include "ad/types.h"

namespace surfsup::ad {

// Overwrites y.
template <class T>
void concat_forward(std::span<const ConstMatRef<T>> parts, MatRef<T> y);

// dL_dparts[i] += the columns of dL_dy that part i occupies (its width is dL_dparts[i].cols()).
template <class T>
void concat_vjp(ConstMatRef<T> dL_dy, std::span<const MatRef<T>> dL_dparts);

// parts[i] = the next parts[i].cols() columns of x; overwrites every part.
template <class T>
void split_forward(ConstMatRef<T> x, std::span<const MatRef<T>> parts);

// The columns of dL_dx that part i came from += dL_dparts[i].
template <class T>
void split_vjp(std::span<const ConstMatRef<T>> dL_dparts, MatRef<T> dL_dx);

// Braced-list forms: concat_forward<float>({a, b, c}, y).
template <class T>
void concat_forward(std::initializer_list<ConstMatRef<T>> parts, MatRef<T> y) {
  concat_forward<T>(std::span<const ConstMatRef<T>>(parts.begin(), parts.size()), y);
}
template <class T>
void concat_vjp(ConstMatRef<T> dL_dy, std::initializer_list<MatRef<T>> dL_dparts) {
  concat_vjp<T>(dL_dy, std::span<const MatRef<T>>(dL_dparts.begin(), dL_dparts.size()));
}
template <class T>
void split_forward(ConstMatRef<T> x, std::initializer_list<MatRef<T>> parts) {
  split_forward<T>(x, std::span<const MatRef<T>>(parts.begin(), parts.size()));
}
template <class T>
void split_vjp(std::initializer_list<ConstMatRef<T>> dL_dparts, MatRef<T> dL_dx) {
  split_vjp<T>(std::span<const ConstMatRef<T>>(dL_dparts.begin(), dL_dparts.size()), dL_dx);
}

}  // namespace surfsup::ad
