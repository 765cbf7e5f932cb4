#include "ad/scatter_add.h"

#include "ad/kernels.h"

namespace surfsup::ad {

template <class T>
void scatter_add_forward(ConstMatRef<T> x, const RowIndex& idx, MatRef<T> y) {
  constexpr std::string_view kOp = "scatter_add_forward";
  detail::check_shape(kOp, "x", x, idx.size(), y.cols());
  detail::check_shape(kOp, "y", y, idx.n_rows(), x.cols());
  detail::add_rows_by_csr<true, T>(x, idx, y);
}

template <class T>
void scatter_add_vjp(ConstMatRef<T> dL_dy, const RowIndex& idx, MatRef<T> dL_dx) {
  constexpr std::string_view kOp = "scatter_add_vjp";
  detail::check_shape(kOp, "dL_dy", dL_dy, idx.n_rows(), dL_dx.cols());
  detail::check_shape(kOp, "dL_dx", dL_dx, idx.size(), dL_dy.cols());
  const IndexSpan rows = idx.indices();
  detail::for_each_row(idx.size(), dL_dx.cols(), [&](Index e) {
    dL_dx.row(e) += dL_dy.row(rows[static_cast<std::size_t>(e)]);
  });
}

#define SURFSUP_AD_INSTANTIATE(T)                                                      \
  template void scatter_add_forward<T>(ConstMatRef<T>, const RowIndex&, MatRef<T>);    \
  template void scatter_add_vjp<T>(ConstMatRef<T>, const RowIndex&, MatRef<T>);
SURFSUP_AD_INSTANTIATE(float)
SURFSUP_AD_INSTANTIATE(double)
#undef SURFSUP_AD_INSTANTIATE

}  // namespace surfsup::ad
