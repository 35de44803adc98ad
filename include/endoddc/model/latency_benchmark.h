// Forward-pass latency benchmark of the inference path, per stage, for one preset, size, device and
// dtype. Used by endoddc_bench; figures are only comparable when measured on the same machine.
#pragma once

#include <array>
#include <string>

#include "endoddc/model/stage_timer.h"

namespace endoddc::model {

struct BenchmarkConfig {
  std::string model = "small";  ///< preset name or YAML file
  int64_t height = 256;
  int64_t width = 320;
  int64_t batch = 1;
  std::string device = "cpu";  ///< "cpu", "cuda", "cuda:N"
  std::string dtype = "fp32";  ///< "fp32", "bf16", "fp16" (weights and inputs cast; DySPN stays fp32)
  int64_t warmup = 2;
  int64_t iters = 10;
  int64_t threads = 0;        ///< intra-op threads; 0 keeps libtorch's default
  int64_t sparse_points = 500;
};

struct LatencyStats {
  double median_ms = 0, p90_ms = 0, mean_ms = 0;
};

struct BenchmarkResult {
  BenchmarkConfig config;
  std::array<LatencyStats, kStageCount> stages;
  LatencyStats total;
  double peak_host_memory_mb = 0;  ///< peak resident set size of the process
  double peak_device_memory_mb = -1;  ///< peak CUDA tensor memory; < 0 on the CPU (not measured)
  int64_t parameters = 0;
  std::string device_name;
};

/// Throws std::invalid_argument for a bad device, dtype or size, and the model's errors.
BenchmarkResult run_latency_benchmark(const BenchmarkConfig& config);
std::string benchmark_to_json(const BenchmarkResult& result);
std::string benchmark_to_text(const BenchmarkResult& result);

}  // namespace endoddc::model
