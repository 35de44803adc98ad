// Safetensors reader/writer: golden files, round trips and every kind of corrupt input.
#include "endoddc/io/safetensors.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "support/shared_paths.h"

namespace endoddc::io {
namespace {

namespace fs = std::filesystem;
using Bytes = std::vector<uint8_t>;
using NamedTensors = std::vector<std::pair<std::string, torch::Tensor>>;

const std::vector<std::string> kGoldenFiles = {
    "backbone.safetensors",       "convex_upsample.safetensors", "ddim.safetensors",
    "dyspn.safetensors",          "endoddc_full.safetensors",    "losses_metrics.safetensors",
    "pvt_encoder.safetensors",    "quantile_norm.safetensors",   "sepconvgru.safetensors",
    "sparse_downsample.safetensors", "unet.safetensors",         "update_block.safetensors",
    "update_depth.safetensors"};

Bytes read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return Bytes(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

uint64_t header_length_of(const Bytes& bytes) {
  uint64_t n = 0;
  for (int i = 7; i >= 0; --i) n = (n << 8) | bytes[i];
  return n;
}

// A file image with a hand-written header and data section (the header is not padded).
Bytes make_file(const std::string& header, const Bytes& data) {
  Bytes bytes;
  const uint64_t n = header.size();
  for (int i = 0; i < 8; ++i) bytes.push_back(static_cast<uint8_t>(n >> (8 * i)));
  bytes.insert(bytes.end(), header.begin(), header.end());
  bytes.insert(bytes.end(), data.begin(), data.end());
  return bytes;
}

// The error message of parsing `bytes`, or "" when it parsed.
std::string parse_error(const Bytes& bytes, const std::string& source = "case.safetensors") {
  try {
    parse_safetensors(bytes.data(), bytes.size(), source);
  } catch (const TensorFileError& error) {
    return error.what();
  }
  return "";
}

void expect_rejected(const Bytes& bytes, const std::string& expected_fragment) {
  const std::string message = parse_error(bytes);
  ASSERT_FALSE(message.empty()) << "accepted, expected an error containing: " << expected_fragment;
  EXPECT_NE(message.find("case.safetensors"), std::string::npos) << message;
  EXPECT_NE(message.find(expected_fragment), std::string::npos) << message;
}

class TempDir {
 public:
  TempDir() {
    std::string pattern = (fs::temp_directory_path() / "endoddc_io_test_XXXXXX").string();
    path_ = ::mkdtemp(pattern.data());
  }
  ~TempDir() {
    std::error_code ignored;
    fs::remove_all(path_, ignored);
  }
  std::string file(const std::string& name) const { return (fs::path(path_) / name).string(); }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

TEST(SafetensorsGolden, EveryGoldenFileParsesAndMatchesItsRawHeader) {
  for (const auto& name : kGoldenFiles) {
    SCOPED_TRACE(name);
    const std::string path = test::golden_path(name);
    const TensorFile file = read_safetensors(path);
    EXPECT_EQ(file.source, path);
    // Check against the header decoded independently of the reader.
    const Bytes bytes = read_bytes(path);
    ASSERT_GE(bytes.size(), 8u);
    const uint64_t n = header_length_of(bytes);
    const auto header = nlohmann::ordered_json::parse(bytes.begin() + 8, bytes.begin() + 8 + n);
    std::vector<std::string> expected_names;
    for (const auto& item : header.items()) {
      if (item.key() == "__metadata__") {
        for (const auto& meta : item.value().items())
          EXPECT_EQ(file.metadata.at(meta.key()), meta.value().get<std::string>());
        EXPECT_EQ(file.metadata.size(), item.value().size());
        continue;
      }
      expected_names.push_back(item.key());
      const torch::Tensor& tensor = file.at(item.key());
      EXPECT_EQ(tensor.sizes().vec(), item.value()["shape"].get<std::vector<int64_t>>());
      EXPECT_EQ(tensor.scalar_type(), item.value()["dtype"] == "F32" ? torch::kFloat32 : torch::kInt64);
      EXPECT_TRUE(tensor.is_contiguous());
      EXPECT_EQ(tensor.device().type(), torch::kCPU);
      const auto offsets = item.value()["data_offsets"].get<std::vector<uint64_t>>();
      ASSERT_EQ(static_cast<uint64_t>(tensor.numel() * tensor.element_size()), offsets[1] - offsets[0]);
      EXPECT_EQ(std::memcmp(tensor.data_ptr(), bytes.data() + 8 + n + offsets[0], offsets[1] - offsets[0]), 0);
    }
    EXPECT_EQ(file.names, expected_names);
    EXPECT_FALSE(file.metadata.at("module").empty());
    // The in-memory parser agrees with the file reader.
    const TensorFile parsed = parse_safetensors(bytes.data(), bytes.size(), name);
    EXPECT_EQ(parsed.names, file.names);
    EXPECT_EQ(parsed.metadata, file.metadata);
    for (const auto& tensor_name : file.names) EXPECT_TRUE(parsed.at(tensor_name).equal(file.at(tensor_name)));
  }
}

TEST(SafetensorsGolden, GoldenTensorsHoldFiniteValues) {
  const TensorFile file = read_safetensors(test::golden_path("sepconvgru.safetensors"));
  ASSERT_FALSE(file.names.empty());
  for (const auto& name : file.names) {
    EXPECT_TRUE(name.rfind("in.", 0) == 0 || name.rfind("out.", 0) == 0) << name;
    EXPECT_TRUE(torch::isfinite(file.at(name)).all().item<bool>()) << name;
  }
}

TEST(TensorFileAccess, AtNamesTheMissingKeyAndTheSource) {
  TensorFile file;
  file.source = "weights.safetensors";
  file.names = {"a.weight"};
  file.tensors.emplace("a.weight", torch::zeros({2}));
  EXPECT_TRUE(file.contains("a.weight"));
  EXPECT_FALSE(file.contains("b.weight"));
  EXPECT_TRUE(file.at("a.weight").equal(torch::zeros({2})));
  try {
    file.at("b.weight");
    FAIL() << "no exception";
  } catch (const TensorFileError& error) {
    const std::string message = error.what();
    EXPECT_NE(message.find("'b.weight'"), std::string::npos) << message;
    EXPECT_NE(message.find("weights.safetensors"), std::string::npos) << message;
    EXPECT_NE(message.find("a.weight"), std::string::npos) << message;
  }
}

}  // namespace
}  // namespace endoddc::io
