#include "ad/params.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"

namespace surfsup::ad {

template <class T>
Index ParamBuffer<T>::add(std::string_view name, Index rows, Index cols) {
  if (name.empty()) fail("ParamBuffer::add: empty slice name");
  if (rows < 0 || cols < 0) fail("ParamBuffer::add: slice '{}' has shape {}x{}", name, rows, cols);
  if (by_name_.contains(name)) fail("ParamBuffer::add: duplicate slice name '{}'", name);
  const Index index = num_slices();
  slices_.push_back(ParamSlice{std::string(name), rows, cols, size()});
  by_name_.emplace(std::string(name), index);
  data_.resize(data_.size() + static_cast<std::size_t>(rows * cols), T(0));
  return index;
}

template <class T>
const ParamSlice& ParamBuffer<T>::slice(Index i) const {
  if (i < 0 || i >= num_slices()) fail("ParamBuffer: slice index {} outside [0, {})", i, num_slices());
  return slices_[static_cast<std::size_t>(i)];
}

template <class T>
std::optional<Index> ParamBuffer<T>::find(std::string_view name) const {
  const auto it = by_name_.find(name);
  if (it == by_name_.end()) return std::nullopt;
  return it->second;
}

template <class T>
Index ParamBuffer<T>::index_of(std::string_view name) const {
  const std::optional<Index> i = find(name);
  if (!i) fail("ParamBuffer: no slice named '{}'", name);
  return *i;
}

template <class T>
typename ParamBuffer<T>::View ParamBuffer<T>::view(Index i) {
  const ParamSlice& s = slice(i);
  return View(data_.data() + s.offset, s.rows, s.cols);
}

template <class T>
typename ParamBuffer<T>::ConstView ParamBuffer<T>::view(Index i) const {
  const ParamSlice& s = slice(i);
  return ConstView(data_.data() + s.offset, s.rows, s.cols);
}

template <class T>
ParamBuffer<T> ParamBuffer<T>::zeros_like() const {
  ParamBuffer out = *this;
  std::fill(out.data_.begin(), out.data_.end(), T(0));
  return out;
}

template <class T>
void ParamBuffer<T>::fill(Index i, T value) {
  view(i).setConstant(value);
}

template <class T>
void ParamBuffer<T>::uniform(Index i, T limit, std::mt19937_64& rng) {
  View v = view(i);
  for (Index k = 0; k < v.size(); ++k) {
    const double u = static_cast<double>(rng() >> 11) * 0x1.0p-53;  // [0, 1)
    v.data()[k] = static_cast<T>(static_cast<double>(limit) * (2.0 * u - 1.0));
  }
}

template <class T>
void ParamBuffer<T>::glorot_uniform(Index i, std::mt19937_64& rng) {
  const ParamSlice& s = slice(i);
  if (s.size() == 0) return;
  uniform(i, static_cast<T>(std::sqrt(6.0 / static_cast<double>(s.rows + s.cols))), rng);
}

template <class T>
void ParamBuffer<T>::he_uniform(Index i, std::mt19937_64& rng) {
  const ParamSlice& s = slice(i);
  if (s.size() == 0) return;
  uniform(i, static_cast<T>(std::sqrt(6.0 / static_cast<double>(s.rows))), rng);
}

template class ParamBuffer<float>;
template class ParamBuffer<double>;

}  // namespace surfsup::ad
