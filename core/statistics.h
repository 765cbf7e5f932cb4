#pragma once
// Rank statistics for comparing two sets of values measured at the same points (e.g. a learned
// model's objective and the ground truth's over a design landscape).
#include <span>
#include <vector>

namespace surfsup {

// 1-based ranks of `v` in increasing order; ties get their mean rank (1, 2.5, 2.5, 4).
// Non-finite values are an error (filter them first).
std::vector<double> ranks(std::span<const double> v);

// Spearman's rank correlation: Pearson's correlation of the ranks (tie-corrected that way).
// NaN if the sizes differ, fewer than 3 points, or either side's ranks are constant.
// Non-finite values are an error.
double spearman(std::span<const double> a, std::span<const double> b);

}  // namespace surfsup
