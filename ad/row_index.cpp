#include "ad/row_index.h"

#include <limits>

#include "core/error.h"

namespace surfsup::ad {

RowIndex::RowIndex(IndexSpan idx, Index n_rows) { assign(idx, n_rows); }

void RowIndex::assign(IndexSpan idx, Index n_rows) {
  const auto clear = [this] {
    idx_.clear();
    order_.clear();
    offsets_.assign(1, 0);
    n_rows_ = 0;
  };
  clear();
  if (n_rows < 0) fail("RowIndex: n_rows is {}, must be >= 0", n_rows);
  if (idx.size() > static_cast<std::size_t>(std::numeric_limits<std::int32_t>::max())) {
    fail("RowIndex: {} indices exceed the int32 range", idx.size());
  }
  offsets_.assign(static_cast<std::size_t>(n_rows) + 1, 0);
  for (std::size_t e = 0; e < idx.size(); ++e) {
    const std::int32_t r = idx[e];
    if (r < 0 || r >= n_rows) {
      clear();
      fail("RowIndex: index {} at position {} outside [0, {})", r, e, n_rows);
    }
    ++offsets_[static_cast<std::size_t>(r) + 1];
  }
  idx_.assign(idx.begin(), idx.end());
  n_rows_ = n_rows;
  for (std::size_t r = 0; r < static_cast<std::size_t>(n_rows); ++r) offsets_[r + 1] += offsets_[r];
  // Stable counting sort: items of a row stay in ascending e. The row cursors start at the
  // offsets and end at the next row's; the offsets are restored afterwards.
  order_.resize(idx_.size());
  for (std::size_t e = 0; e < idx_.size(); ++e) {
    const auto r = static_cast<std::size_t>(idx_[e]);
    order_[static_cast<std::size_t>(offsets_[r]++)] = static_cast<std::int32_t>(e);
  }
  for (std::size_t r = static_cast<std::size_t>(n_rows); r > 0; --r) offsets_[r] = offsets_[r - 1];
  offsets_[0] = 0;
}

}  // namespace surfsup::ad
