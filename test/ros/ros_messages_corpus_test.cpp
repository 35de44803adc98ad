// The ROS message fuzzer's committed corpus (fuzz/corpus_ros_messages/), replayed through the same
// harness: every input must be answered by a result that keeps its contract or by a
// ConversionError (a finding aborts the test), and the corpus must reach every message kind,
// accepted and refused.
#include <gtest/gtest.h>

#include <array>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "ros_messages_harness.h"

namespace endoddc_fuzz {
namespace {

namespace fs = std::filesystem;

const fs::path kCorpus = fs::path(ENDODDC_SOURCE_DIR) / "fuzz" / "corpus_ros_messages";

std::vector<uint8_t> read_bytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

TEST(RosMessagesCorpus, EveryInputIsConvertedOrRefusedWithAConversionError) {
  ASSERT_TRUE(fs::is_directory(kCorpus)) << kCorpus;
  std::array<int, kMessageKinds> accepted{}, refused{};
  int inputs = 0;
  for (const auto& entry : fs::directory_iterator(kCorpus)) {
    if (!entry.is_regular_file()) continue;
    const auto bytes = read_bytes(entry.path());
    SCOPED_TRACE(entry.path().filename().string());
    // A finding aborts inside the harness, naming the input's kind and the broken promise.
    const auto outcome = convert_fuzzed_messages(bytes.data(), bytes.size());
    EXPECT_EQ(outcome.kind, message_kind_of(bytes.data(), bytes.size()));
    EXPECT_EQ(outcome.accepted, outcome.rejection.empty()) << outcome.rejection;
    ++(outcome.accepted ? accepted : refused)[static_cast<size_t>(outcome.kind)];
    ++inputs;
  }
  EXPECT_GT(inputs, 0);
  for (int kind = 0; kind < kMessageKinds; ++kind) {
    const char* name = message_kind_name(static_cast<MessageKind>(kind));
    EXPECT_GT(accepted[kind], 0) << "no accepted " << name << " in the corpus";
    EXPECT_GT(refused[kind], 0) << "no refused " << name << " in the corpus";
  }
}

}  // namespace
}  // namespace endoddc_fuzz
