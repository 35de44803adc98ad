#include "bench/bench_tool.h"

#include <algorithm>
#include <iomanip>
#include <nlohmann/json.hpp>
#include <sstream>

#include "common/pipeline_flags.h"
#include "endoddc/data/random.h"
#include "endoddc/data/sparse_sampling.h"
#include "endoddc/synthetic/synthetic_colon.h"
#include "endoddc/io/config_error.h"
#include "endoddc/pipeline/completion_pipeline.h"
#include "endoddc/pipeline/device.h"

namespace endoddc::tools {
namespace {

// A rendered colon frame (realistic image statistics) with `points` uniform sparse samples.
pipeline::CompletionInput synthetic_frame(int64_t height, int64_t width, int64_t points) {
  synthetic::ColonRenderOptions render;
  render.height = height;
  render.width = width;
  const synthetic::SyntheticColon colon(synthetic::ColonSceneOptions{}, /*seed=*/1);
  const auto frame = colon.render(colon.path_pose(synthetic::CameraPathOptions{}, 0), render);
  const auto sample = synthetic::to_depth_sample(frame, "bench");
  data::Rng rng(7);
  pipeline::CompletionInput input;
  input.image = torch::from_blob(const_cast<uint8_t*>(frame.rgb.data()), {height, width, 3}, torch::kUInt8).clone();
  input.K = frame.K;
  input.sparse_depth_mm = data::sample_uniform(sample.gt_depth_mm, points, rng)[0];
  return input;
}

nlohmann::ordered_json stats_json(const eval::LatencyStats& s) {
  return {{"median", s.median_ms}, {"p90", s.p90_ms}, {"p99", s.p99_ms}, {"mean", s.mean_ms}, {"max", s.max_ms}};
}

}  // namespace

void add_bench_flags(CLI::App& app, BenchmarkConfig& config) {
  add_pipeline_flags(app, config.pipeline, PipelineFlagGroups{/*correction_spacing=*/false, /*self_check=*/false,
                                                              /*gpu_speed=*/true});
  app.add_option("--height", config.height, "frame height");
  app.add_option("--width", config.width, "frame width");
  app.add_option("--iters", config.iters, "measured iterations");
  app.add_option("--warmup", config.warmup, "warm-up iterations");
  app.add_option("--sparse-points", config.sparse_points, "valid sparse samples per frame");
}

BenchmarkResult run_latency_benchmark(const BenchmarkConfig& config) {
  if (config.iters < 1 || config.warmup < 0) throw io::ConfigError("bench: iters must be >= 1 and warmup >= 0");
  if (config.height < 1 || config.width < 1 || config.sparse_points < 1) {
    throw io::ConfigError("bench: height, width and sparse_points must be positive");
  }
  torch::manual_seed(0);  // random weights, when no weights file is given, are the same every run
  pipeline::CompletionPipeline completion(config.pipeline);

  BenchmarkResult result;
  result.config = config;
  result.model_name = completion.model_name();
  result.device_name = completion.device().str();
  result.sampling = pipeline::describe_sampling(completion.model_options());
  const auto frame = synthetic_frame(config.height, config.width, config.sparse_points);

  pipeline::reset_device_peak_memory(completion.device());  // the weights stay counted
  std::array<std::vector<double>, pipeline::kPipelineStageCount> stage_ms;
  std::vector<double> total_ms;
  // The first frame of a graphed pipeline captures the graph: never one of the measured frames.
  const int64_t warmup = config.pipeline.cuda_graphs ? std::max<int64_t>(config.warmup, 1) : config.warmup;
  for (int64_t i = 0; i < warmup + config.iters; ++i) {
    const auto out = completion.complete(frame);
    if (i < warmup) continue;
    total_ms.push_back(out.timings.total_ms);
    for (std::size_t s = 0; s < pipeline::kPipelineStageCount; ++s) stage_ms[s].push_back(out.timings.stage_ms[s]);
  }
  for (std::size_t s = 0; s < pipeline::kPipelineStageCount; ++s) result.stages[s] = eval::summarize_latency(stage_ms[s]);
  result.total = eval::summarize_latency(total_ms);
  result.graphs = completion.graph_status();
  result.peak_host_memory_mb = pipeline::peak_host_memory_mb();
  result.peak_device_memory_mb = pipeline::device_peak_memory_mb(completion.device());
  return result;
}

std::string benchmark_to_json(const BenchmarkResult& r) {
  nlohmann::ordered_json j;
  j["model"] = r.model_name;
  j["height"] = r.config.height;
  j["width"] = r.config.width;
  j["device"] = r.device_name;
  j["sampling"] = r.sampling;
  const auto& p = r.config.pipeline;
  j["precision"] = p.precision;
  j["cuda_graphs"] = r.graphs;
  j["channels_last"] = p.channels_last;
  j["stage_timing"] = p.stage_timing;
  j["sample_correction"] = p.sample_correction.enabled;
  j["iters"] = r.config.iters;
  j["warmup"] = r.config.warmup;
  j["threads"] = torch::get_num_threads();
  j["sparse_points"] = r.config.sparse_points;
  j["total_ms_median"] = r.total.median_ms;
  j["total_ms_p90"] = r.total.p90_ms;
  j["total_ms"] = stats_json(r.total);
  for (std::size_t s = 0; s < pipeline::kPipelineStageCount; ++s) {
    const std::string name = pipeline::stage_name(static_cast<pipeline::PipelineStage>(s));
    j[name + "_ms_median"] = r.stages[s].median_ms;
    j[name + "_ms_p90"] = r.stages[s].p90_ms;
  }
  j["peak_host_memory_mb"] = r.peak_host_memory_mb;
  if (r.peak_device_memory_mb >= 0) j["peak_device_memory_mb"] = r.peak_device_memory_mb;
  return j.dump(2);
}

std::string benchmark_to_text(const BenchmarkResult& r) {
  const auto& p = r.config.pipeline;
  std::ostringstream out;
  out << "endoddc_bench: " << r.model_name << ", frame " << r.config.height << "x" << r.config.width << ", "
      << r.device_name << ", " << p.precision << ", " << torch::get_num_threads() << " threads, "
      << r.config.iters << " iterations after " << r.config.warmup << " warm-up\n";
  out << "  diffusion: " << r.sampling << "\n";
  std::string stages;
  for (const auto& stage : p.channels_last) stages += (stages.empty() ? "" : ", ") + stage;
  out << "  CUDA graphs: " << r.graphs << "; channels-last stages: " << (stages.empty() ? "none" : stages)
      << (p.stage_timing ? "" : "; stages not timed")
      << (p.sample_correction.enabled ? "" : "; no sample correction") << "\n";
  out << std::fixed << std::setprecision(2);
  out << "  stage         median ms      p90 ms\n";
  for (std::size_t s = 0; s < pipeline::kPipelineStageCount; ++s) {
    out << "  " << std::left << std::setw(12) << pipeline::stage_name(static_cast<pipeline::PipelineStage>(s))
        << std::right << std::setw(11) << r.stages[s].median_ms << std::setw(12) << r.stages[s].p90_ms << "\n";
  }
  out << "  " << std::left << std::setw(12) << "total" << std::right << std::setw(11) << r.total.median_ms
      << std::setw(12) << r.total.p90_ms << "\n";
  out << "  peak host memory " << r.peak_host_memory_mb << " MB\n";
  if (r.peak_device_memory_mb >= 0) out << "  peak device memory " << r.peak_device_memory_mb << " MB\n";
  return out.str();
}

}  // namespace endoddc::tools
