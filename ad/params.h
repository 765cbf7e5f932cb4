#pragma once
// ParamBuffer: every parameter of a network in one flat contiguous vector, cut into named slices
// (name, rows, cols, offset). The network reads its weights as matrix views of slices, the
// gradient is a second buffer of the same layout (zeros_like), and the optimizer (Adam) and the
// HDF5 checkpoint see the flat values() plus the slice table. A slice is stored row-major, so its
// view is a Mat-shaped Map; slices are packed back to back in the order they were added.
//
// add() grows the vector: views and values() taken before it are invalidated. Build the layout
// first (networks add their slices when constructed), then initialise and use.
#include <cstdint>
#include <map>
#include <optional>
#include <random>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "ad/types.h"

namespace surfsup::ad {

struct ParamSlice {
  std::string name;
  Index rows = 0;
  Index cols = 0;
  Index offset = 0;  // into the flat vector, in scalars
  Index size() const { return rows * cols; }
  bool operator==(const ParamSlice&) const = default;
};

template <class T>
class ParamBuffer {
 public:
  using View = Eigen::Map<Mat<T>>;
  using ConstView = Eigen::Map<const Mat<T>>;

  // Appends a zero-filled slice and returns its index. Throws Error on a duplicate or empty name,
  // or negative sizes.
  Index add(std::string_view name, Index rows, Index cols);

  Index num_slices() const { return static_cast<Index>(slices_.size()); }
  const std::vector<ParamSlice>& slices() const { return slices_; }
  const ParamSlice& slice(Index i) const;
  std::optional<Index> find(std::string_view name) const;
  Index index_of(std::string_view name) const;  // throws Error if absent

  Index size() const { return static_cast<Index>(data_.size()); }  // scalars in all
  Eigen::Map<Vec<T>> values() { return {data_.data(), size()}; }
  Eigen::Map<const Vec<T>> values() const { return {data_.data(), size()}; }

  // Slice i as a rows x cols row-major matrix view.
  View view(Index i);
  ConstView view(Index i) const;
  View view(std::string_view name) { return view(index_of(name)); }
  ConstView view(std::string_view name) const { return view(index_of(name)); }

  bool same_layout(const ParamBuffer& other) const { return slices_ == other.slices_; }
  // Same layout, all values zero (a gradient buffer).
  ParamBuffer zeros_like() const;
  // Same layout, values converted (float network <-> double gradient checks).
  template <class U>
  ParamBuffer<U> cast() const;

  // Initialisers for one slice. Random ones draw from rng in a fixed, platform-independent way
  // (53-bit uniforms from the raw 64-bit outputs), so a seed gives the same network everywhere.
  void fill(Index i, T value);
  void uniform(Index i, T limit, std::mt19937_64& rng);  // U(-limit, limit)
  // For a weight W (fan_in rows x fan_out cols) of y = x W:
  void glorot_uniform(Index i, std::mt19937_64& rng);  // limit sqrt(6 / (fan_in + fan_out))
  void he_uniform(Index i, std::mt19937_64& rng);      // limit sqrt(6 / fan_in), for ReLU inputs

 private:
  std::vector<ParamSlice> slices_;
  std::map<std::string, Index, std::less<>> by_name_;
  std::vector<T> data_;
};

template <class T>
template <class U>
ParamBuffer<U> ParamBuffer<T>::cast() const {
  ParamBuffer<U> out;
  for (const ParamSlice& s : slices_) out.add(s.name, s.rows, s.cols);
  out.values() = values().template cast<U>();
  return out;
}

extern template class ParamBuffer<float>;
extern template class ParamBuffer<double>;

}  // namespace surfsup::ad
