// Latency statistics of a run: nearest-rank percentiles, so every reported figure is a latency
// that was actually measured (no interpolation between two frames).
#pragma once

#include <cstdint>
#include <vector>

namespace endoddc::eval {

/// The `q`-th percentile (q in [0, 100]) of `values` by the nearest-rank method: the smallest value
/// with at least q % of the values at or below it, i.e. sorted[ceil(q / 100 * n) - 1], and the
/// minimum for q = 0. The median (q = 50) of an even count is the lower of the two middle values.
/// Throws std::invalid_argument for an empty list, a NaN value, or q outside [0, 100].
double nearest_rank_percentile(std::vector<double> values, double q);

/// Summary of per-frame latencies, ms.
struct LatencyStats {
  double median_ms = 0.0;  ///< nearest-rank 50th percentile
  double p90_ms = 0.0;     ///< nearest-rank 90th percentile
  double p99_ms = 0.0;     ///< nearest-rank 99th percentile
  double mean_ms = 0.0;
  double max_ms = 0.0;
  int64_t count = 0;
};

/// The statistics of `ms`; an empty list gives all zeros and count 0. Throws std::invalid_argument
/// for a NaN value.
LatencyStats summarize_latency(std::vector<double> ms);

}  // namespace endoddc::eval
