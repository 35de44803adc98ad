// The logic of endoddc_bench: per-stage latency of CompletionPipeline::complete (what the nodelet
// runs, pre- and post-processing included) on a rendered synthetic frame. Figures are only
// comparable when measured on the same machine.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "endoddc/eval/latency_stats.h"
#include "endoddc/pipeline/completion_pipeline.h"
#include "endoddc/pipeline/stage_timer.h"

namespace endoddc::tools {

struct BenchmarkConfig {
  /// The pipeline as the flags of add_pipeline_flags set it (--weights, --model, --device,
  /// --precision, --threads, --network-height/width, --no-sample-correction, the sampling flags,
  /// --cuda-graphs, --channels-last, --no-stage-timing); PipelineOptions' defaults: the shipped
  /// model, libtorch's thread pool, the model's input size.
  pipeline::PipelineOptions pipeline;
  int64_t height = 256;         ///< camera frame size
  int64_t width = 320;
  int64_t warmup = 2;
  int64_t iters = 10;
  int64_t sparse_points = 500;
};

struct BenchmarkResult {
  BenchmarkConfig config;
  std::string model_name;
  std::string device_name;
  std::string sampling;  ///< the diffusion schedule that ran (describe_sampling)
  std::string graphs;    ///< CompletionPipeline::graph_status() after the run
  std::array<eval::LatencyStats, pipeline::kPipelineStageCount> stages;
  eval::LatencyStats total;
  double peak_host_memory_mb = 0;     ///< peak resident set size of the process
  double peak_device_memory_mb = -1;  ///< peak CUDA tensor memory; < 0 where not measured (CPU)
};

/// The command line of endoddc_bench (all but --json): the pipeline's flags (common/pipeline_flags.h,
/// with --cuda-graphs, --channels-last and --no-stage-timing), --height, --width, --iters, --warmup,
/// --sparse-points.
void add_bench_flags(CLI::App& app, BenchmarkConfig& config);
/// Throws io::ConfigError for a bad configuration and the pipeline's errors.
BenchmarkResult run_latency_benchmark(const BenchmarkConfig& config);
std::string benchmark_to_json(const BenchmarkResult& result);
std::string benchmark_to_text(const BenchmarkResult& result);

}  // namespace endoddc::tools
