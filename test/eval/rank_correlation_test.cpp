#include "endoddc/eval/rank_correlation.h"

#include <gtest/gtest.h>

#include "endoddc/eval/eval_error.h"

namespace endoddc::eval {
namespace {

TEST(RankCorrelation, TiesShareTheirAverageRank) {
  EXPECT_EQ(average_ranks({10, 30, 20, 30}), (std::vector<double>{1, 3.5, 2, 3.5}));
}

TEST(RankCorrelation, MeasuresOrderNotValues) {
  EXPECT_DOUBLE_EQ(spearman_rank_correlation({1, 2, 3, 4}, {10, 200, 3000, 40000}), 1.0);
  EXPECT_DOUBLE_EQ(spearman_rank_correlation({1, 2, 3, 4}, {4, 3, 2, 1}), -1.0);
  // One swapped pair of five: 1 - 6 * 2 / (5 * 24) = 0.9 (the no-ties formula).
  EXPECT_NEAR(spearman_rank_correlation({1, 2, 3, 4, 5}, {1, 2, 3, 5, 4}), 0.9, 1e-12);
  EXPECT_DOUBLE_EQ(spearman_rank_correlation({1, 2, 3}, {7, 7, 7}), 0.0);
  EXPECT_THROW(spearman_rank_correlation({1}, {1}), EvalError);
  EXPECT_THROW(spearman_rank_correlation({1, 2}, {1, 2, 3}), EvalError);
}

}  // namespace
}  // namespace endoddc::eval
