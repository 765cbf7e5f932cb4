#include "ad/concat.h"

#include "ad/kernels.h"

namespace surfsup::ad {
namespace {

// Checks that parts of the given row count tile `cols` columns; M is ConstMatRef or MatRef.
template <class M>
void check_tiling(std::string_view op, std::span<const M> parts, Index rows, Index cols) {
  Index total = 0;
  for (std::size_t i = 0; i < parts.size(); ++i) {
    if (parts[i].rows() != rows) fail("{}: part {} has {} rows, expected {}", op, i, parts[i].rows(), rows);
    total += parts[i].cols();
  }
  if (total != cols) fail("{}: parts have {} columns in all, expected {}", op, total, cols);
}

}  // namespace

template <class T>
void concat_forward(std::span<const ConstMatRef<T>> parts, MatRef<T> y) {
  check_tiling("concat_forward", parts, y.rows(), y.cols());
  detail::for_each_row(y.rows(), y.cols(), [&](Index i) {
    Index col = 0;
    for (const ConstMatRef<T>& p : parts) {
      y.row(i).segment(col, p.cols()) = p.row(i);
      col += p.cols();
    }
  });
}

template <class T>
void concat_vjp(ConstMatRef<T> dL_dy, std::span<const MatRef<T>> dL_dparts) {
  check_tiling("concat_vjp", dL_dparts, dL_dy.rows(), dL_dy.cols());
  detail::for_each_row(dL_dy.rows(), dL_dy.cols(), [&](Index i) {
    Index col = 0;
    for (MatRef<T> p : dL_dparts) {
      p.row(i) += dL_dy.row(i).segment(col, p.cols());
      col += p.cols();
    }
  });
}

template <class T>
void split_forward(ConstMatRef<T> x, std::span<const MatRef<T>> parts) {
  check_tiling("split_forward", parts, x.rows(), x.cols());
  detail::for_each_row(x.rows(), x.cols(), [&](Index i) {
    Index col = 0;
    for (MatRef<T> p : parts) {
      p.row(i) = x.row(i).segment(col, p.cols());
      col += p.cols();
    }
  });
}

template <class T>
void split_vjp(std::span<const ConstMatRef<T>> dL_dparts, MatRef<T> dL_dx) {
  check_tiling("split_vjp", dL_dparts, dL_dx.rows(), dL_dx.cols());
  detail::for_each_row(dL_dx.rows(), dL_dx.cols(), [&](Index i) {
    Index col = 0;
    for (const ConstMatRef<T>& p : dL_dparts) {
      dL_dx.row(i).segment(col, p.cols()) += p.row(i);
      col += p.cols();
    }
  });
}

#define SURFSUP_AD_INSTANTIATE(T)                                                          \
  template void concat_forward<T>(std::span<const ConstMatRef<T>>, MatRef<T>);             \
  template void concat_vjp<T>(ConstMatRef<T>, std::span<const MatRef<T>>);                 \
  template void split_forward<T>(ConstMatRef<T>, std::span<const MatRef<T>>);              \
  template void split_vjp<T>(std::span<const ConstMatRef<T>>, MatRef<T>);
SURFSUP_AD_INSTANTIATE(float)
SURFSUP_AD_INSTANTIATE(double)
#undef SURFSUP_AD_INSTANTIATE

}  // namespace surfsup::ad
