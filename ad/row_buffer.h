#pragma once
// RowBuffer: a row-major matrix (an Eigen::Map over storage it owns) whose allocation keeps its
// capacity. resize() to a shape that fits reuses the storage; only a larger one reallocates, with
// a little headroom. Workspaces over graphs whose edge count changes every step (a rollout, an
// adjoint reverse pass, training on graphs of different sizes) hold their per-edge activations in
// RowBuffers, so they stop allocating once they have seen their largest graph.
//
// Storage of 1 MiB or more is mapped pages of its own (mmap, transparent huge pages advised),
// returned to the system when the buffer grows or dies; smaller storage comes from the heap. So the big blocks never go through
// glibc's heap, whose free lists fragment under a stream of large blocks of slightly different
// sizes (the 200 MB of extra peak RSS in results/bench/adjoint.md before this type existed).
//
// Semantics: an Eigen expression of the current shape (it is an Eigen::Map<Mat<T>>: row(),
// middleRows(), noalias(), binds to MatRef / ConstMatRef / OptMatRef). resize() keeps no values.
// Copies copy the values into their own storage; moves take the storage. Like any Eigen::Map it
// never resizes on assignment: resize() before assigning an expression (a product) of another
// shape (unchecked in release builds, where Eigen's assertions are off).
#include <cstddef>
#include <new>
#include <utility>

#include "ad/types.h"

namespace surfsup::ad {

namespace detail {
// `bytes` bytes (> 0), 64-byte aligned; throws std::bad_alloc. Freed with the same size.
void* row_buffer_allocate(std::size_t bytes);
void row_buffer_free(void* p, std::size_t bytes) noexcept;
}  // namespace detail

template <class T>
class RowBuffer : public Eigen::Map<Mat<T>> {
  using Base = Eigen::Map<Mat<T>>;

 public:
  RowBuffer() : Base(nullptr, 0, 0) {}
  RowBuffer(Index rows, Index cols) : RowBuffer() { resize(rows, cols); }
  RowBuffer(const RowBuffer& other) : RowBuffer() { *this = other; }
  RowBuffer(RowBuffer&& other) noexcept : RowBuffer() { swap(other); }
  ~RowBuffer() { release(); }

  RowBuffer& operator=(const RowBuffer& other) {
    if (this != &other) {
      resize(other.rows(), other.cols());
      Base::operator=(other);
    }
    return *this;
  }
  RowBuffer& operator=(RowBuffer&& other) noexcept {
    if (this != &other) swap(other);
    return *this;
  }
  // Value assignment from an expression of the same shape (as Eigen::Map's).
  template <class D>
  RowBuffer& operator=(const Eigen::DenseBase<D>& x) {
    Base::operator=(x);
    return *this;
  }

  // Shape rows x cols; reallocates only when rows * cols exceeds the capacity (then to 1/16 more).
  void resize(Index rows, Index cols) {
    const Index need = rows * cols;
    if (need > capacity_) {
      release();
      const Index cap = need + need / 16;
      data_ = static_cast<T*>(detail::row_buffer_allocate(static_cast<std::size_t>(cap) * sizeof(T)));
      capacity_ = cap;
    }
    rebind(rows, cols);
  }
  using Base::setZero;
  void setZero(Index rows, Index cols) {
    resize(rows, cols);
    Base::setZero();
  }

  // Scalars allocated (>= size()).
  Index capacity() const { return capacity_; }
  std::size_t capacity_bytes() const { return static_cast<std::size_t>(capacity_) * sizeof(T); }

  void swap(RowBuffer& other) noexcept {
    const Index rows = this->rows(), cols = this->cols();
    std::swap(data_, other.data_);
    std::swap(capacity_, other.capacity_);
    rebind(other.rows(), other.cols());
    other.rebind(rows, cols);
  }

 private:
  void rebind(Index rows, Index cols) {
    // Eigen::Map's documented way to point it elsewhere: placement new over the base.
    new (static_cast<Base*>(this)) Base(data_, rows, cols);
  }
  void release() noexcept {
    if (data_) detail::row_buffer_free(data_, static_cast<std::size_t>(capacity_) * sizeof(T));
    data_ = nullptr;
    capacity_ = 0;
    rebind(0, 0);
  }

  T* data_ = nullptr;
  Index capacity_ = 0;
};

}  // namespace surfsup::ad
