// endoddc_bench: per-stage latency of the completion pipeline (see bench_tool.h).
#include <CLI/CLI.hpp>
#include <iostream>

#include "bench/bench_tool.h"
#include "common/tool_main.h"

int main(int argc, char** argv) {
  endoddc::tools::BenchmarkConfig config;
  bool json = false;
  CLI::App app{"endoddc_bench: per-stage latency of the EndoDDC completion pipeline", "endoddc_bench"};
  endoddc::tools::add_bench_flags(app, config);
  app.add_flag("--json", json, "print JSON instead of a table");
  CLI11_PARSE(app, argc, argv);
  return endoddc::tools::run_tool("endoddc_bench", [&] {
    const auto result = endoddc::tools::run_latency_benchmark(config);
    std::cout << (json ? endoddc::tools::benchmark_to_json(result) + "\n" : endoddc::tools::benchmark_to_text(result));
    return 0;
  });
}
