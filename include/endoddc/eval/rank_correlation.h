// Spearman's rank correlation: how well one per-frame quantity orders the frames like another
// (the evaluator's measure of how the pipeline's self-check tracks the true error).
#pragma once

#include <vector>

namespace endoddc::eval {

/// Ranks 1..n with ties given their average rank.
std::vector<double> average_ranks(const std::vector<double>& values);

/// Pearson correlation of the average ranks of a and b, in [-1, 1]. Throws EvalError when the
/// sizes differ or fewer than 2 values are given; 0 when either side is constant (no order).
double spearman_rank_correlation(const std::vector<double>& a, const std::vector<double>& b);

}  // namespace endoddc::eval
