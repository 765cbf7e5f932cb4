#include "ad/row_index.h"

#include <limits>

#include "core/error.h"

namespace surfsup::ad {

RowIndex::RowIndex(IndexSpan idx, Index n_rows) : idx_(idx.begin(), idx.end()), n_rows_(n_rows) {
  if (n_rows < 0) fail("RowIndex: n_rows is {}, must be >= 0", n_rows);
  if (idx.size() > static_cast<std::size_t>(std::numeric_limits<std::int32_t>::max())) {
    fail("RowIndex: {} indices exceed the int32 range", idx.size());
  }
  offsets_.assign(static_cast<std::size_t>(n_rows) + 1, 0);
  for (std::size_t e = 0; e < idx_.size(); ++e) {
    const std::int32_t r = idx_[e];
    if (r < 0 || r >= n_rows) fail("RowIndex: index {} at position {} outside [0, {})", r, e, n_rows);
    ++offsets_[static_cast<std::size_t>(r) + 1];
  }
  for (std::size_t r = 0; r < static_cast<std::size_t>(n_rows); ++r) offsets_[r + 1] += offsets_[r];
  // Stable counting sort: items of a row stay in ascending e.
  order_.resize(idx_.size());
  std::vector<std::int32_t> next(offsets_.begin(), offsets_.end() - 1);
  for (std::size_t e = 0; e < idx_.size(); ++e) {
    order_[static_cast<std::size_t>(next[static_cast<std::size_t>(idx_[e])]++)] = static_cast<std::int32_t>(e);
  }
}

}  // namespace surfsup::ad
