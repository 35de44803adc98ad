// endoddc_bench: per-stage forward latency of a model preset (see latency_benchmark.h).
#include <CLI/CLI.hpp>
#include <iostream>

#include "endoddc/model/latency_benchmark.h"

int main(int argc, char** argv) {
  endoddc::model::BenchmarkConfig config;
  bool json = false;
  CLI::App app{"endoddc_bench: per-stage latency of the EndoDDC inference forward"};
  app.add_option("--preset,--model", config.model, "preset name (paper, small, tiny) or model YAML file");
  app.add_option("--height", config.height, "input height (multiple of 4)");
  app.add_option("--width", config.width, "input width (multiple of 4)");
  app.add_option("--batch", config.batch, "batch size");
  app.add_option("--device", config.device, "cpu | cuda | cuda:N");
  app.add_option("--dtype", config.dtype, "fp32 | bf16 | fp16")->check(CLI::IsMember({"fp32", "bf16", "fp16"}));
  app.add_option("--iters", config.iters, "measured iterations");
  app.add_option("--warmup", config.warmup, "warm-up iterations");
  app.add_option("--threads", config.threads, "intra-op threads (0 = libtorch default)");
  app.add_option("--sparse-points", config.sparse_points, "valid sparse samples per frame");
  app.add_flag("--json", json, "print JSON instead of a table");
  CLI11_PARSE(app, argc, argv);
  try {
    const auto result = endoddc::model::run_latency_benchmark(config);
    std::cout << (json ? endoddc::model::benchmark_to_json(result) + "\n" : endoddc::model::benchmark_to_text(result));
  } catch (const c10::Error& e) {
    // e.g. a dtype whose kernels this libtorch's CPU build lacks (bf16/fp16 are meant for CUDA).
    std::cerr << "endoddc_bench: " << e.what_without_backtrace() << "\n";
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "endoddc_bench: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
