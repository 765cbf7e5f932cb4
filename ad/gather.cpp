#include "ad/gather.h"

#include "ad/kernels.h"

namespace surfsup::ad {

template <class T>
void gather_forward(ConstMatRef<T> x, const RowIndex& idx, MatRef<T> y) {
  constexpr std::string_view kOp = "gather_forward";
  detail::check_shape(kOp, "x", x, idx.n_rows(), y.cols());
  detail::check_shape(kOp, "y", y, idx.size(), x.cols());
  const IndexSpan rows = idx.indices();
  detail::for_each_row(idx.size(), x.cols(), [&](Index e) {
    y.row(e) = x.row(rows[static_cast<std::size_t>(e)]);
  });
}

template <class T>
void gather_vjp(ConstMatRef<T> dL_dy, const RowIndex& idx, MatRef<T> dL_dx) {
  constexpr std::string_view kOp = "gather_vjp";
  detail::check_shape(kOp, "dL_dy", dL_dy, idx.size(), dL_dx.cols());
  detail::check_shape(kOp, "dL_dx", dL_dx, idx.n_rows(), dL_dy.cols());
  detail::add_rows_by_csr<false, T>(dL_dy, idx, dL_dx);
}

#define SURFSUP_AD_INSTANTIATE(T)                                                 \
  template void gather_forward<T>(ConstMatRef<T>, const RowIndex&, MatRef<T>);    \
  template void gather_vjp<T>(ConstMatRef<T>, const RowIndex&, MatRef<T>);
SURFSUP_AD_INSTANTIATE(float)
SURFSUP_AD_INSTANTIATE(double)
#undef SURFSUP_AD_INSTANTIATE

}  // namespace surfsup::ad
