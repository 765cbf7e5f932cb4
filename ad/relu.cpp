#include "ad/relu.h"

#include "ad/kernels.h"

namespace surfsup::ad {

template <class T>
void relu_forward(ConstMatRef<T> x, MatRef<T> y) {
  detail::check_shape("relu_forward", "y", y, x.rows(), x.cols());
  detail::for_each_row(x.rows(), x.cols(),
                       [&](Index i) { y.row(i) = x.row(i).cwiseMax(T(0)); });
}

template <class T>
void relu_vjp(ConstMatRef<T> y, ConstMatRef<T> dL_dy, MatRef<T> dL_dx) {
  detail::check_shape("relu_vjp", "dL_dy", dL_dy, y.rows(), y.cols());
  detail::check_shape("relu_vjp", "dL_dx", dL_dx, y.rows(), y.cols());
  detail::for_each_row(y.rows(), y.cols(), [&](Index i) {
    dL_dx.row(i).array() += (y.row(i).array() > T(0)).select(dL_dy.row(i).array(), T(0));
  });
}

template <class T>
void relu_vjp_in_place(ConstMatRef<T> y, MatRef<T> g) {
  detail::check_shape("relu_vjp_in_place", "g", g, y.rows(), y.cols());
  detail::for_each_row(y.rows(), y.cols(), [&](Index i) {
    g.row(i).array() = (y.row(i).array() > T(0)).select(g.row(i).array(), T(0));
  });
}

#define SURFSUP_AD_INSTANTIATE(T)                                            \
  template void relu_forward<T>(ConstMatRef<T>, MatRef<T>);                  \
  template void relu_vjp<T>(ConstMatRef<T>, ConstMatRef<T>, MatRef<T>);      \
  template void relu_vjp_in_place<T>(ConstMatRef<T>, MatRef<T>);
SURFSUP_AD_INSTANTIATE(float)
SURFSUP_AD_INSTANTIATE(double)
#undef SURFSUP_AD_INSTANTIATE

}  // namespace surfsup::ad
