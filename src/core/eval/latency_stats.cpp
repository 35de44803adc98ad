#include "endoddc/eval/latency_stats.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>
#include <string>

namespace endoddc::eval {

namespace {

void check_no_nan(const std::vector<double>& values, const char* what) {
  // std::sort with NaN has no strict weak order, so a NaN would silently scramble the ranks.
  if (std::any_of(values.begin(), values.end(), [](double v) { return std::isnan(v); }))
    throw std::invalid_argument(std::string(what) + ": NaN value");
}

// Rank (1-based) of the q-th percentile among n sorted values. q * n is formed before dividing so
// that whole percentages of whole counts are exact (90 * 10 / 100 = 9, not 9.000000000000002).
size_t nearest_rank(double q, size_t n) {
  const double exact = q * static_cast<double>(n) / 100.0;
  const auto rank = static_cast<size_t>(std::ceil(exact - 1e-9));
  return std::clamp<size_t>(rank, 1, n);
}

double percentile_of_sorted(const std::vector<double>& sorted, double q) {
  return sorted[nearest_rank(q, sorted.size()) - 1];
}

}  // namespace

double nearest_rank_percentile(std::vector<double> values, double q) {
  if (values.empty()) throw std::invalid_argument("nearest_rank_percentile: no values");
  if (!(q >= 0.0 && q <= 100.0))
    throw std::invalid_argument("nearest_rank_percentile: q must lie in [0, 100], got " + std::to_string(q));
  check_no_nan(values, "nearest_rank_percentile");
  std::sort(values.begin(), values.end());
  return percentile_of_sorted(values, q);
}

LatencyStats summarize_latency(std::vector<double> ms) {
  LatencyStats stats;
  if (ms.empty()) return stats;
  check_no_nan(ms, "summarize_latency");
  std::sort(ms.begin(), ms.end());
  stats.count = static_cast<int64_t>(ms.size());
  stats.median_ms = percentile_of_sorted(ms, 50.0);
  stats.p90_ms = percentile_of_sorted(ms, 90.0);
  stats.p99_ms = percentile_of_sorted(ms, 99.0);
  stats.mean_ms = std::accumulate(ms.begin(), ms.end(), 0.0) / static_cast<double>(ms.size());
  stats.max_ms = ms.back();
  return stats;
}

}  // namespace endoddc::eval
