// endoddc_evaluate: metrics, latency and memory of the completion pipeline on a dataset's test
// frames, beside the classical baselines (see evaluate_tool.h).
#include <iostream>

#include "common/tool_main.h"
#include "evaluate/evaluate_tool.h"

int main(int argc, char** argv) {
  return endoddc::tools::run_tool("endoddc_evaluate", [&] {
    return endoddc::tools::evaluate_main(argc, argv, std::cout, std::cerr);
  });
}
