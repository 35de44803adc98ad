// The error boundary of every endoddc_* main.
#include "common/tool_main.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <sstream>
#include <stdexcept>

namespace endoddc::tools {
namespace {

TEST(RunTool, PassesTheBodysExitStatusThrough) {
  std::ostringstream err;
  EXPECT_EQ(run_tool("endoddc_x", [] { return 0; }, err), 0);
  EXPECT_EQ(run_tool("endoddc_x", [] { return 3; }, err), 3);
  EXPECT_TRUE(err.str().empty());
}

TEST(RunTool, LibtorchErrorsAreOneLineWithoutABacktrace) {
  std::ostringstream err;
  const int status = run_tool("endoddc_x", [] {
    TORCH_CHECK(false, "the frame is 7x9");
    return 0;
  }, err);
  EXPECT_EQ(status, 1);
  EXPECT_EQ(err.str().rfind("endoddc_x: error: the frame is 7x9", 0), 0u) << err.str();
  EXPECT_EQ(err.str().find("Exception raised from"), std::string::npos) << err.str();
  EXPECT_EQ(err.str().find("frame #"), std::string::npos) << err.str();
}

TEST(RunTool, OtherExceptionsBecomeAMessage) {
  std::ostringstream err;
  EXPECT_EQ(run_tool("endoddc_x", []() -> int { throw std::runtime_error("no such folder"); }, err), 1);
  EXPECT_EQ(err.str(), "endoddc_x: error: no such folder\n");
  err.str("");
  EXPECT_EQ(run_tool("endoddc_x", []() -> int { throw 42; }, err), 1);
  EXPECT_EQ(err.str(), "endoddc_x: error: unknown exception\n");
}

}  // namespace
}  // namespace endoddc::tools
