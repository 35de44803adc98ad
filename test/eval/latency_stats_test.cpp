// Nearest-rank percentiles and latency summaries: known values, edge cases and contract errors.
#include "endoddc/eval/latency_stats.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>
#include <vector>

namespace endoddc::eval {
namespace {

std::vector<double> one_to(int n) {
  std::vector<double> v(static_cast<size_t>(n));
  std::iota(v.begin(), v.end(), 1.0);
  return v;
}

TEST(NearestRankPercentile, KnownValues) {
  const auto v = one_to(10);
  EXPECT_EQ(nearest_rank_percentile(v, 50), 5.0);  // lower middle value of an even count
  EXPECT_EQ(nearest_rank_percentile(v, 90), 9.0);
  EXPECT_EQ(nearest_rank_percentile(v, 91), 10.0);
  EXPECT_EQ(nearest_rank_percentile(v, 99), 10.0);
  EXPECT_EQ(nearest_rank_percentile(v, 100), 10.0);
  EXPECT_EQ(nearest_rank_percentile(v, 0), 1.0);
  EXPECT_EQ(nearest_rank_percentile(v, 10), 1.0);
  EXPECT_EQ(nearest_rank_percentile(v, 10.5), 2.0);
  EXPECT_EQ(nearest_rank_percentile({3.0, 1.0, 2.0}, 50), 2.0);
  EXPECT_EQ(nearest_rank_percentile({1, 2, 3, 4}, 25), 1.0);
  EXPECT_EQ(nearest_rank_percentile({1, 2, 3, 4}, 26), 2.0);
}

TEST(NearestRankPercentile, WholePercentagesOfWholeCountsAreExact) {
  // 29 / 100 * 100 is 28.999999999999996 in floating point; the rank must still be 29.
  const auto v = one_to(100);
  for (int q = 1; q <= 100; ++q) EXPECT_EQ(nearest_rank_percentile(v, q), static_cast<double>(q)) << "q " << q;
}

TEST(NearestRankPercentile, IndependentOfInputOrder) {
  auto v = one_to(37);
  std::reverse(v.begin(), v.end());
  std::rotate(v.begin(), v.begin() + 11, v.end());
  EXPECT_EQ(nearest_rank_percentile(v, 50), 19.0);
  EXPECT_EQ(nearest_rank_percentile(v, 90), 34.0);  // ceil(33.3) = 34
}

TEST(NearestRankPercentile, RejectsBadInput) {
  EXPECT_THROW(nearest_rank_percentile({}, 50), std::invalid_argument);
  EXPECT_THROW(nearest_rank_percentile({1.0}, -1), std::invalid_argument);
  EXPECT_THROW(nearest_rank_percentile({1.0}, 100.5), std::invalid_argument);
  EXPECT_THROW(nearest_rank_percentile({1.0}, std::nan("")), std::invalid_argument);
  EXPECT_THROW(nearest_rank_percentile({1.0, std::nan(""), 2.0}, 50), std::invalid_argument);
}

TEST(SummarizeLatency, EmptyIsAllZero) {
  const auto s = summarize_latency({});
  EXPECT_EQ(s.count, 0);
  EXPECT_EQ(s.median_ms, 0.0);
  EXPECT_EQ(s.p90_ms, 0.0);
  EXPECT_EQ(s.p99_ms, 0.0);
  EXPECT_EQ(s.mean_ms, 0.0);
  EXPECT_EQ(s.max_ms, 0.0);
}

TEST(SummarizeLatency, KnownValues) {
  auto v = one_to(100);
  std::reverse(v.begin(), v.end());
  const auto s = summarize_latency(v);
  EXPECT_EQ(s.count, 100);
  EXPECT_EQ(s.median_ms, 50.0);
  EXPECT_EQ(s.p90_ms, 90.0);
  EXPECT_EQ(s.p99_ms, 99.0);
  EXPECT_DOUBLE_EQ(s.mean_ms, 50.5);
  EXPECT_EQ(s.max_ms, 100.0);
}

TEST(SummarizeLatency, OneValueIsEveryStatistic) {
  const auto s = summarize_latency({7.25});
  EXPECT_EQ(s.count, 1);
  EXPECT_EQ(s.median_ms, 7.25);
  EXPECT_EQ(s.p90_ms, 7.25);
  EXPECT_EQ(s.p99_ms, 7.25);
  EXPECT_EQ(s.mean_ms, 7.25);
  EXPECT_EQ(s.max_ms, 7.25);
}

TEST(SummarizeLatency, ASingleOutlierMovesOnlyTheTail) {
  std::vector<double> v(99, 10.0);
  v.push_back(1000.0);
  const auto s = summarize_latency(v);
  EXPECT_EQ(s.median_ms, 10.0);
  EXPECT_EQ(s.p90_ms, 10.0);
  EXPECT_EQ(s.p99_ms, 10.0);  // rank 99 of 100
  EXPECT_EQ(s.max_ms, 1000.0);
  EXPECT_DOUBLE_EQ(s.mean_ms, (99 * 10.0 + 1000.0) / 100.0);
}

TEST(SummarizeLatency, RejectsNan) { EXPECT_THROW(summarize_latency({1.0, std::nan("")}), std::invalid_argument); }

}  // namespace
}  // namespace endoddc::eval
