#include "ad/linear.h"

#include "ad/kernels.h"

namespace surfsup::ad {

template <class T>
void linear_forward(ConstMatRef<T> x, ConstMatRef<T> w, ConstMatRef<T> b, MatRef<T> y) {
  constexpr std::string_view kOp = "linear_forward";
  if (w.rows() != x.cols()) fail("{}: x is {}x{} but W has {} rows", kOp, x.rows(), x.cols(), w.rows());
  detail::check_shape(kOp, "y", y, x.rows(), w.cols());
  if (b.size() == 0) {
    y.noalias() = x * w;
    return;
  }
  detail::check_shape(kOp, "b", b, 1, w.cols());
  // Start from the broadcast bias (a write-only pass, in place of the zeroing "=" would do),
  // then accumulate the product.
  detail::for_each_row(y.rows(), y.cols(), [&](Index i) { y.row(i) = b.row(0); });
  y.noalias() += x * w;
}

namespace {

// dL_db += colsum(dL_dy), reduced in fixed row chunks.
template <class T>
void add_column_sums(ConstMatRef<T> dL_dy, MatRef<T> dL_db) {
  detail::check_shape("add_column_sums", "dL_db", dL_db, 1, dL_dy.cols());
  detail::reduce_rows<T>(
      dL_dy.rows(), dL_dy.cols(),
      [&](Index r0, Index r1, auto acc) {
        for (Index i = r0; i < r1; ++i) acc += dL_dy.row(i);
      },
      dL_db);
}

}  // namespace

template <class T>
void linear_vjp(ConstMatRef<T> x, ConstMatRef<T> w, ConstMatRef<T> dL_dy, OptMatRef<T> dL_dx,
                OptMatRef<T> dL_dw, OptMatRef<T> dL_db) {
  constexpr std::string_view kOp = "linear_vjp";
  if (w.rows() != x.cols()) fail("{}: x is {}x{} but W has {} rows", kOp, x.rows(), x.cols(), w.rows());
  detail::check_shape(kOp, "dL_dy", dL_dy, x.rows(), w.cols());
  if (dL_dx) {
    detail::check_shape(kOp, "dL_dx", *dL_dx, x.rows(), x.cols());
    dL_dx->noalias() += dL_dy * w.transpose();
  }
  if (dL_dw) {
    detail::check_shape(kOp, "dL_dw", *dL_dw, w.rows(), w.cols());
    dL_dw->noalias() += x.transpose() * dL_dy;
  }
  if (dL_db) add_column_sums<T>(dL_dy, *dL_db);
}

#define SURFSUP_AD_INSTANTIATE(T)                                                              \
  template void linear_forward<T>(ConstMatRef<T>, ConstMatRef<T>, ConstMatRef<T>, MatRef<T>); \
  template void linear_vjp<T>(ConstMatRef<T>, ConstMatRef<T>, ConstMatRef<T>, OptMatRef<T>,   \
                              OptMatRef<T>, OptMatRef<T>);
SURFSUP_AD_INSTANTIATE(float)
SURFSUP_AD_INSTANTIATE(double)
#undef SURFSUP_AD_INSTANTIATE

}  // namespace surfsup::ad
