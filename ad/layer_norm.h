#pragma once
// layer_norm over the features of each row, with gain and bias:
//   y = (x - mean) * rstd * gain + bias,  rstd = 1 / sqrt(var + eps),
// mean and (biased) var taken over the row's columns. x, y: n x c; gain, bias: 1 x c.
#include <vector>

#include "ad/types.h"

namespace surfsup::ad {

inline constexpr double kLayerNormEps = 1e-5;

// Per-row statistics the VJP needs; reused across calls (std::vector keeps its capacity, so a
// smaller n reallocates nothing).
template <class T>
struct LayerNormSaved {
  std::vector<T> mean;  // n
  std::vector<T> rstd;  // n
};

// Overwrites y and saved. y may be x itself (in place), but the VJP needs the input x.
template <class T>
void layer_norm_forward(ConstMatRef<T> x, ConstMatRef<T> gain, ConstMatRef<T> bias, MatRef<T> y,
                        LayerNormSaved<T>& saved, T eps = T(kLayerNormEps));

// Adds into dL_dx (n x c), dL_dgain, dL_dbias (1 x c); null ones are skipped. x is the forward's
// input, saved its statistics. dL_dgain and dL_dbias are reduced in fixed row chunks
// (deterministic for any thread count).
template <class T>
void layer_norm_vjp(ConstMatRef<T> x, ConstMatRef<T> gain, const LayerNormSaved<T>& saved,
                    ConstMatRef<T> dL_dy, OptMatRef<T> dL_dx, OptMatRef<T> dL_dgain,
                    OptMatRef<T> dL_dbias);

}  // namespace surfsup::ad
