#pragma once
// Matrix types shared by every ad/ op.
//
// Activations are contiguous row-major matrices: one row per item (node, edge), one column per
// feature. Ops take their inputs as ConstMatRef (no copy for row-major storage with unit inner
// stride: Mat, Map, row or column blocks; anything else, e.g. a column-major matrix, is silently
// copied into a temporary) and write into MatRef outputs (Mat, Map, blocks; never a copy).
//
// Ops are function templates instantiated for float and double in their .cpp files. The scalar
// cannot be deduced through Eigen::Ref, so callers name it: linear_forward<float>(x, w, b, y).
#include <cstdint>
#include <optional>
#include <span>
#include <type_traits>

#include <Eigen/Core>

namespace surfsup::ad {

using Index = Eigen::Index;

template <class T>
using Mat = Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
template <class T>
using Vec = Eigen::Matrix<T, Eigen::Dynamic, 1>;
template <class T>
using MatRef = Eigen::Ref<Mat<T>>;
template <class T>
using ConstMatRef = Eigen::Ref<const Mat<T>>;

// int32 row indices (senders, receivers); never differentiated.
using IndexSpan = std::span<const std::int32_t>;

// A nullable MatRef for optional outputs (mostly gradients a caller does not want): binds like
// MatRef (Mat, Map, blocks, temporaries of those) or to nullptr / {} for "not wanted".
// Shallow const, like a pointer: a const OptMatRef still writes into the matrix it views.
template <class T>
class OptMatRef {
 public:
  OptMatRef() = default;
  // Implicit on purpose: ops are called with plain matrices, maps, blocks or nullptr.
  OptMatRef(std::nullptr_t) {}
  template <class D>
    requires std::is_constructible_v<MatRef<T>, D&>
  OptMatRef(D&& m) : ref_(std::in_place, m) {}
  OptMatRef(const OptMatRef& other) { *this = other; }
  // Rebinds the view (Eigen::Ref's own assignment would copy the viewed values instead).
  OptMatRef& operator=(const OptMatRef& other) {
    if (this != &other) {
      ref_.reset();
      if (other.ref_) ref_.emplace(*other.ref_);
    }
    return *this;
  }

  explicit operator bool() const { return ref_.has_value(); }
  MatRef<T>& operator*() const { return *ref_; }
  MatRef<T>* operator->() const { return &*ref_; }

 private:
  mutable std::optional<MatRef<T>> ref_;
};

}  // namespace surfsup::ad
