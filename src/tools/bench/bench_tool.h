// The logic of endoddc_bench: per-stage latency of CompletionPipeline::complete (what the nodelet
// runs, pre- and post-processing included) on a rendered synthetic frame. Figures are only
// comparable when measured on the same machine.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "endoddc/eval/latency_stats.h"
#include "endoddc/pipeline/diffusion_sampling.h"
#include "endoddc/pipeline/stage_timer.h"

namespace endoddc::tools {

struct BenchmarkConfig {
  std::string model;    ///< preset name or model YAML (random weights); neither this nor `weights`: the shipped model
  std::string weights;  ///< safetensors weights with their options
  int64_t height = 256;         ///< camera frame size
  int64_t width = 320;
  int64_t network_height = 0;   ///< 0 = the model's input size (the pipeline resizes the frame to it)
  int64_t network_width = 0;
  std::string device = "cpu";      ///< cpu | cuda | cuda:N
  std::string precision = "fp32";  ///< fp32 | bf16 | fp16: autocast mixed precision (pipeline/precision.h)
  int64_t warmup = 2;
  int64_t iters = 10;
  int64_t threads = 0;  ///< intra-op threads; 0 keeps libtorch's default
  int64_t sparse_points = 500;
  pipeline::DiffusionSampling sampling;  ///< the diffusion schedule (default: the model's)
  bool cuda_graphs = false;               ///< replay a CUDA graph (the first warm-up frame captures it)
  std::vector<std::string> channels_last;  ///< network stages in NHWC (pipeline/memory_format.h)
  bool stage_timing = true;  ///< per-stage times (a GPU synchronises at every stage boundary)
  bool sample_correction = true;  ///< the pipeline's sample correction (pipeline/sample_correction.h)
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

/// Throws io::ConfigError for a bad configuration and the pipeline's errors.
BenchmarkResult run_latency_benchmark(const BenchmarkConfig& config);
std::string benchmark_to_json(const BenchmarkResult& result);
std::string benchmark_to_text(const BenchmarkResult& result);

}  // namespace endoddc::tools
