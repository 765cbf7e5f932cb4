#pragma once
// RowIndex: an int32 index array idx (length m) into the rows of a table with n_rows rows, plus its
// inverse in CSR form (for each target row r, the positions e with idx[e] == r, ascending).
// gather reads rows through idx; scatter_add (and gather's VJP) sum rows through the CSR, one
// output row per thread, each summing its items in ascending e: bitwise the same result as the
// serial loop "for e: y[idx[e]] += x[e]", for any thread count.
// Built once per graph (O(m + n_rows), counting sort) and reused by every gather and scatter.
#include <cstdint>
#include <vector>

#include "ad/types.h"

namespace surfsup::ad {

class RowIndex {
 public:
  RowIndex() = default;
  // Copies idx. Throws Error if an index lies outside [0, n_rows) or n_rows < 0.
  RowIndex(IndexSpan idx, Index n_rows);
  // As the constructor, into this object's storage (kept capacity: no allocation when idx and
  // n_rows are no larger than before). On a throw the index is left empty (n_rows 0).
  void assign(IndexSpan idx, Index n_rows);

  Index size() const { return static_cast<Index>(idx_.size()); }  // m, the number of items
  Index n_rows() const { return n_rows_; }
  IndexSpan indices() const { return idx_; }
  // Items e that land on row r: order()[offsets()[r] .. offsets()[r + 1]), ascending.
  std::span<const std::int32_t> offsets() const { return offsets_; }
  std::span<const std::int32_t> order() const { return order_; }
  // Bytes allocated (at capacity).
  std::size_t bytes() const {
    return (idx_.capacity() + offsets_.capacity() + order_.capacity()) * sizeof(std::int32_t);
  }

 private:
  std::vector<std::int32_t> idx_;
  Index n_rows_ = 0;
  std::vector<std::int32_t> offsets_ = {0};
  std::vector<std::int32_t> order_;
};

}  // namespace surfsup::ad
