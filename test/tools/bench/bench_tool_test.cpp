// endoddc_bench's command line (the pipeline's shared flags with the GPU speed group) and a short
// run of the benchmark on the tiny model.
#include "bench/bench_tool.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <string>
#include <vector>

namespace endoddc::tools {
namespace {

// Parses `args` (without the program name) into `config`; throws CLI11's ParseError.
void parse(std::vector<std::string> args, BenchmarkConfig& config) {
  args.insert(args.begin(), "endoddc_bench");
  std::vector<const char*> argv;
  for (const auto& a : args) argv.push_back(a.c_str());
  CLI::App app{"endoddc_bench"};
  add_bench_flags(app, config);
  app.parse(static_cast<int>(argv.size()), argv.data());
}

TEST(BenchTool, DefaultsAreThePipelinesOwn) {
  BenchmarkConfig config;
  parse({}, config);
  // The shipped model on the CPU in fp32, libtorch's thread pool, stages timed, no CUDA graphs.
  EXPECT_EQ(pipeline::pipeline_options_to_json(config.pipeline),
            pipeline::pipeline_options_to_json(pipeline::PipelineOptions{}));
  EXPECT_EQ(config.height, 256);
  EXPECT_EQ(config.width, 320);
  EXPECT_EQ(config.warmup, 2);
  EXPECT_EQ(config.iters, 10);
  EXPECT_EQ(config.sparse_points, 500);
}

TEST(BenchTool, ParsesEveryFlag) {
  BenchmarkConfig config;
  parse({"--preset", "tiny", "--dtype", "bf16", "--device", "cuda:1", "--threads", "3", "--network-height", "64",
         "--network-width", "80", "--height", "100", "--width", "120", "--iters", "4", "--warmup", "1",
         "--sparse-points", "50", "--sampling", "reference", "--sampling-steps", "2", "--timestep-spacing",
         "trailing", "--start-step", "5", "--cuda-graphs", "--channels-last", "backbone,spn", "--no-stage-timing",
         "--no-sample-correction"},
        config);
  const auto& p = config.pipeline;
  EXPECT_EQ(p.model, "tiny");
  EXPECT_EQ(p.precision, "bf16");
  EXPECT_EQ(p.device, "cuda:1");
  EXPECT_EQ(p.threads, 3);
  EXPECT_EQ(p.network_height, 64);
  EXPECT_EQ(p.network_width, 80);
  EXPECT_EQ(p.sampling.preset, "reference");
  EXPECT_EQ(p.sampling.steps, 2);
  EXPECT_EQ(p.sampling.spacing, "trailing");
  EXPECT_EQ(p.sampling.start_step, 5);
  EXPECT_TRUE(p.cuda_graphs);
  EXPECT_EQ(p.channels_last, (std::vector<std::string>{"backbone", "spn"}));
  EXPECT_FALSE(p.stage_timing);
  EXPECT_FALSE(p.sample_correction.enabled);
  EXPECT_EQ(config.height, 100);
  EXPECT_EQ(config.width, 120);
  EXPECT_EQ(config.iters, 4);
  EXPECT_EQ(config.warmup, 1);
  EXPECT_EQ(config.sparse_points, 50);

  BenchmarkConfig named;  // the long names of the aliases
  parse({"--model", "small", "--precision", "fp16"}, named);
  EXPECT_EQ(named.pipeline.model, "small");
  EXPECT_EQ(named.pipeline.precision, "fp16");
}

TEST(BenchTool, RejectsBadCommandLines) {
  BenchmarkConfig config;
  EXPECT_THROW(parse({"--weights", "w.safetensors", "--model", "tiny"}, config), CLI::ParseError);
  EXPECT_THROW(parse({"--dtype", "fp64"}, config), CLI::ParseError);
  // Flags of the other pipeline tools only.
  EXPECT_THROW(parse({"--self-check"}, config), CLI::ParseError);
  EXPECT_THROW(parse({"--correction-spacing", "2"}, config), CLI::ParseError);
}

TEST(BenchTool, TimesTheTinyModel) {
  BenchmarkConfig config;
  parse({"--preset", "tiny", "--height", "64", "--width", "80", "--network-height", "64", "--network-width", "80",
         "--threads", "1", "--iters", "2", "--warmup", "0", "--sparse-points", "50", "--no-stage-timing"},
        config);
  const auto result = run_latency_benchmark(config);
  EXPECT_EQ(result.device_name, "cpu");
  EXPECT_GT(result.total.median_ms, 0.0);
  const auto json = nlohmann::json::parse(benchmark_to_json(result));
  EXPECT_EQ(json.at("precision"), "fp32");
  EXPECT_EQ(json.at("stage_timing"), false);
  EXPECT_EQ(json.at("sample_correction"), true);
  EXPECT_EQ(json.at("iters"), 2);
  EXPECT_NE(benchmark_to_text(result).find("stages not timed"), std::string::npos);
}

}  // namespace
}  // namespace endoddc::tools
