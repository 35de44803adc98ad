// endoddc_bench: per-stage latency of the completion pipeline (see bench_tool.h).
#include <CLI/CLI.hpp>
#include <iostream>

#include "bench/bench_tool.h"
#include "common/sampling_flags.h"
#include "common/tool_main.h"

int main(int argc, char** argv) {
  endoddc::tools::BenchmarkConfig config;
  bool json = false;
  CLI::App app{"endoddc_bench: per-stage latency of the EndoDDC completion pipeline", "endoddc_bench"};
  app.add_option("--preset,--model", config.model, "preset name (paper, small, tiny) or model YAML file (random weights); default: the shipped model");
  app.add_option("--weights", config.weights, "safetensors weights (their options choose the model)");
  app.add_option("--height", config.height, "frame height");
  app.add_option("--width", config.width, "frame width");
  app.add_option("--network-height", config.network_height, "network input height (0 = the model's input size)");
  app.add_option("--network-width", config.network_width, "network input width (0 = the model's input size)");
  app.add_option("--device", config.device, "cpu | cuda | cuda:N");
  app.add_option("--dtype,--precision", config.precision, "fp32 | bf16 | fp16 (autocast mixed precision)")
      ->check(CLI::IsMember({"fp32", "bf16", "fp16"}));
  app.add_option("--iters", config.iters, "measured iterations");
  app.add_option("--warmup", config.warmup, "warm-up iterations");
  app.add_option("--threads", config.threads, "intra-op threads (0 = libtorch default)");
  app.add_option("--sparse-points", config.sparse_points, "valid sparse samples per frame");
  endoddc::tools::add_sampling_flags(app, config.sampling);
  app.add_flag("--cuda-graphs", config.cuda_graphs, "replay the network as a CUDA graph (CUDA only)");
  app.add_option("--channels-last", config.channels_last,
                 "network stages in channels-last memory format, comma-separated: backbone,gru,diffusion,spn")
      ->delimiter(',');
  bool no_stage_timing = false;
  app.add_flag("--no-sample-correction{false}", config.sample_correction,
               "leave out the pipeline's sample correction (postprocess)");
  app.add_flag("--no-stage-timing", no_stage_timing,
               "time only the whole frame (no device synchronisation at every stage boundary)");
  app.add_flag("--json", json, "print JSON instead of a table");
  CLI11_PARSE(app, argc, argv);
  config.stage_timing = !no_stage_timing;
  return endoddc::tools::run_tool("endoddc_bench", [&] {
    const auto result = endoddc::tools::run_latency_benchmark(config);
    std::cout << (json ? endoddc::tools::benchmark_to_json(result) + "\n" : endoddc::tools::benchmark_to_text(result));
    return 0;
  });
}
