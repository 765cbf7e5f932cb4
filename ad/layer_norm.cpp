#include "ad/layer_norm.h"

#include <cmath>

#include "ad/kernels.h"

namespace surfsup::ad {

template <class T>
void layer_norm_forward(ConstMatRef<T> x, ConstMatRef<T> gain, ConstMatRef<T> bias, MatRef<T> y,
                        LayerNormSaved<T>& saved, T eps) {
  constexpr std::string_view kOp = "layer_norm_forward";
  const Index n = x.rows();
  const Index c = x.cols();
  if (c == 0) fail("{}: x has no columns", kOp);
  detail::check_shape(kOp, "gain", gain, 1, c);
  detail::check_shape(kOp, "bias", bias, 1, c);
  detail::check_shape(kOp, "y", y, n, c);
  saved.mean.resize(static_cast<std::size_t>(n));
  saved.rstd.resize(static_cast<std::size_t>(n));
  const T inv_c = T(1) / T(c);
  // One visit per row: the row stays in L1 while its mean, variance and output are computed.
  detail::for_each_row(n, 2 * c, [&](Index i) {
    const auto xi = x.row(i).array();
    const T mean = xi.sum() * inv_c;
    const T var = (xi - mean).square().sum() * inv_c;
    const T rstd = T(1) / std::sqrt(var + eps);
    saved.mean[static_cast<std::size_t>(i)] = mean;
    saved.rstd[static_cast<std::size_t>(i)] = rstd;
    y.row(i).array() = (xi - mean) * rstd * gain.row(0).array() + bias.row(0).array();
  });
}

template <class T>
void layer_norm_vjp(ConstMatRef<T> x, ConstMatRef<T> gain, const LayerNormSaved<T>& saved,
                    ConstMatRef<T> dL_dy, OptMatRef<T> dL_dx, OptMatRef<T> dL_dgain,
                    OptMatRef<T> dL_dbias) {
  constexpr std::string_view kOp = "layer_norm_vjp";
  const Index n = x.rows();
  const Index c = x.cols();
  detail::check_shape(kOp, "gain", gain, 1, c);
  detail::check_shape(kOp, "dL_dy", dL_dy, n, c);
  if (static_cast<Index>(saved.mean.size()) != n || static_cast<Index>(saved.rstd.size()) != n) {
    fail("{}: saved statistics are for {} rows, x has {}", kOp, saved.mean.size(), n);
  }
  const T inv_c = T(1) / T(c);
  if (dL_dx) {
    detail::check_shape(kOp, "dL_dx", *dL_dx, n, c);
    MatRef<T>& dx = *dL_dx;
    // dL_dx = rstd (g - mean(g) - xhat mean(g xhat)), g = dL_dy * gain, xhat = (x - mean) rstd.
    detail::for_each_row(n, 3 * c, [&](Index i) {
      const T mean = saved.mean[static_cast<std::size_t>(i)];
      const T rstd = saved.rstd[static_cast<std::size_t>(i)];
      const auto xhat = (x.row(i).array() - mean) * rstd;
      const auto g = dL_dy.row(i).array() * gain.row(0).array();
      const T g_mean = g.sum() * inv_c;
      const T gx_mean = (g * xhat).sum() * inv_c;
      dx.row(i).array() += rstd * (g - g_mean - xhat * gx_mean);
    });
  }
  if (dL_dgain || dL_dbias) {
    if (dL_dgain) detail::check_shape(kOp, "dL_dgain", *dL_dgain, 1, c);
    if (dL_dbias) detail::check_shape(kOp, "dL_dbias", *dL_dbias, 1, c);
    // One reduction for both: columns [0, c) sum dL_dy * xhat, [c, 2c) sum dL_dy.
    Mat<T> sums = Mat<T>::Zero(1, 2 * c);
    detail::reduce_rows<T>(
        n, 2 * c,
        [&](Index r0, Index r1, auto acc) {
          for (Index i = r0; i < r1; ++i) {
            const auto dy = dL_dy.row(i).array();
            acc.leftCols(c).array() += dy * ((x.row(i).array() - saved.mean[i]) * saved.rstd[i]);
            acc.rightCols(c).array() += dy;
          }
        },
        sums);
    if (dL_dgain) *dL_dgain += sums.leftCols(c);
    if (dL_dbias) *dL_dbias += sums.rightCols(c);
  }
}

#define SURFSUP_AD_INSTANTIATE(T)                                                             \
  template void layer_norm_forward<T>(ConstMatRef<T>, ConstMatRef<T>, ConstMatRef<T>,        \
                                      MatRef<T>, LayerNormSaved<T>&, T);                      \
  template void layer_norm_vjp<T>(ConstMatRef<T>, ConstMatRef<T>, const LayerNormSaved<T>&,   \
                                  ConstMatRef<T>, OptMatRef<T>, OptMatRef<T>, OptMatRef<T>);
SURFSUP_AD_INSTANTIATE(float)
SURFSUP_AD_INSTANTIATE(double)
#undef SURFSUP_AD_INSTANTIATE

}  // namespace surfsup::ad
