// Safetensors reader/writer: golden files, round trips and every kind of corrupt input.
#include "endoddc/io/safetensors.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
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


NamedTensors all_dtype_tensors() {
  torch::manual_seed(7);
  return {
      {"f32", torch::randn({2, 3})},
      {"f64", torch::randn({4}, torch::kFloat64)},
      {"f16", torch::randn({3, 1}).to(torch::kFloat16)},
      {"bf16", torch::randn({5}).to(torch::kBFloat16)},
      {"i64", torch::tensor({std::numeric_limits<int64_t>::min(), int64_t{-1}, std::numeric_limits<int64_t>::max()})},
      {"i32", torch::randint(-1000, 1000, {2, 2}, torch::kInt32)},
      {"i16", torch::randint(-300, 300, {3}, torch::kInt16)},
      {"i8", torch::randint(-128, 127, {6}, torch::kInt8)},
      {"u8", torch::randint(0, 255, {2, 1, 2}, torch::kUInt8)},
      {"bool", torch::tensor({true, false, true})},
      {"scalar", torch::tensor(3.5)},
      {"num_batches_tracked", torch::tensor(int64_t{42})},
      {"empty", torch::zeros({0, 3})},
  };
}

void expect_same_content(const TensorFile& file, const NamedTensors& tensors) {
  ASSERT_EQ(file.names.size(), tensors.size());
  ASSERT_EQ(file.tensors.size(), tensors.size());
  for (size_t i = 0; i < tensors.size(); ++i) {
    const auto& [name, expected] = tensors[i];
    SCOPED_TRACE(name);
    EXPECT_EQ(file.names[i], name);
    const torch::Tensor& got = file.at(name);
    EXPECT_EQ(got.scalar_type(), expected.scalar_type());
    EXPECT_EQ(got.sizes(), expected.sizes());
    EXPECT_TRUE(got.is_contiguous());
    EXPECT_TRUE(torch::equal(got, expected.contiguous()));
  }
}

TEST(SafetensorsRoundTrip, AllDtypesScalarsEmptyTensorsAndMetadataSurviveAFile) {
  TempDir dir;
  const NamedTensors tensors = all_dtype_tensors();
  const std::map<std::string, std::string> metadata = {
      {"model_options", R"({"preset": "tiny", "gru_iters": 5})"}, {"source", "unit test"}, {"unicode", "µm → mm"}};
  const std::string path = dir.file("all.safetensors");
  write_safetensors(path, tensors, metadata);
  const TensorFile file = read_safetensors(path);
  expect_same_content(file, tensors);
  EXPECT_EQ(file.metadata, metadata);
  EXPECT_EQ(file.source, path);
  // The file and the in-memory encoding are the same bytes.
  EXPECT_EQ(read_bytes(path), encode_safetensors(tensors, metadata));
}

TEST(SafetensorsRoundTrip, WrittenHeaderFollowsTheFormat) {
  const NamedTensors tensors = all_dtype_tensors();
  const Bytes bytes = encode_safetensors(tensors, {{"k", "v"}});
  const uint64_t n = header_length_of(bytes);
  EXPECT_EQ((8 + n) % 8, 0u) << "data section should start 8-byte aligned";
  const auto header = nlohmann::ordered_json::parse(bytes.begin() + 8, bytes.begin() + 8 + n);
  EXPECT_EQ(header.at("__metadata__").dump(), R"({"k":"v"})");
  uint64_t expected_begin = 0;
  size_t index = 0;
  for (const auto& item : header.items()) {
    if (item.key() == "__metadata__") continue;
    ASSERT_LT(index, tensors.size());
    EXPECT_EQ(item.key(), tensors[index].first);
    const auto offsets = item.value().at("data_offsets").get<std::vector<uint64_t>>();
    EXPECT_EQ(offsets[0], expected_begin);
    expected_begin = offsets[1];
    ++index;
  }
  EXPECT_EQ(index, tensors.size());
  EXPECT_EQ(bytes.size(), 8 + n + expected_begin);
  EXPECT_EQ(header.at("f16").at("dtype"), "F16");
  EXPECT_EQ(header.at("bf16").at("dtype"), "BF16");
  EXPECT_EQ(header.at("bool").at("dtype"), "BOOL");
  EXPECT_EQ(header.at("scalar").at("shape").dump(), "[]");
}

TEST(SafetensorsRoundTrip, EmptyFileAndNoMetadata) {
  const Bytes bytes = encode_safetensors({});
  const TensorFile file = parse_safetensors(bytes.data(), bytes.size(), "empty");
  EXPECT_TRUE(file.names.empty());
  EXPECT_TRUE(file.tensors.empty());
  EXPECT_TRUE(file.metadata.empty());
  const std::string header(bytes.begin() + 8, bytes.end());
  EXPECT_EQ(header.find("__metadata__"), std::string::npos);
}

TEST(SafetensorsRoundTrip, NonContiguousInputIsStoredByValue) {
  const torch::Tensor base = torch::arange(12, torch::kFloat32).reshape({3, 4});
  const torch::Tensor transposed = base.t();  // [4,3], not contiguous
  const torch::Tensor strided = base.slice(1, 0, 4, 2);  // [3,2]
  const Bytes bytes = encode_safetensors({{"t", transposed}, {"s", strided}});
  const TensorFile file = parse_safetensors(bytes.data(), bytes.size(), "mem");
  EXPECT_TRUE(torch::equal(file.at("t"), transposed));
  EXPECT_TRUE(torch::equal(file.at("s"), strided));
  EXPECT_TRUE(file.at("t").is_contiguous());
}

TEST(SafetensorsRoundTrip, TensorsOwnTheirMemory) {
  Bytes bytes = encode_safetensors({{"x", torch::ones({4})}});
  const TensorFile file = parse_safetensors(bytes.data(), bytes.size(), "mem");
  std::fill(bytes.begin(), bytes.end(), uint8_t{0});
  bytes.clear();
  bytes.shrink_to_fit();
  EXPECT_TRUE(torch::equal(file.at("x"), torch::ones({4})));
}

TEST(SafetensorsWrite, OverwritesAtomicallyAndLeavesNoTemporaryFile) {
  TempDir dir;
  const std::string path = dir.file("w.safetensors");
  write_safetensors(path, {{"a", torch::zeros({2})}});
  write_safetensors(path, {{"b", torch::ones({3})}});
  const TensorFile file = read_safetensors(path);
  EXPECT_EQ(file.names, std::vector<std::string>{"b"});
  size_t entries = 0;
  for (const auto& entry : fs::directory_iterator(dir.path())) {
    EXPECT_EQ(entry.path().filename(), "w.safetensors");
    ++entries;
  }
  EXPECT_EQ(entries, 1u);
}

TEST(SafetensorsWrite, InvalidInputThrowsAndKeepsTheOldFile) {
  TempDir dir;
  const std::string path = dir.file("keep.safetensors");
  write_safetensors(path, {{"a", torch::zeros({2})}});
  const Bytes before = read_bytes(path);
  const auto expect_write_error = [&](const NamedTensors& tensors, const std::string& fragment) {
    try {
      write_safetensors(path, tensors);
      ADD_FAILURE() << "no exception, expected: " << fragment;
    } catch (const TensorFileError& error) {
      const std::string message = error.what();
      EXPECT_NE(message.find(fragment), std::string::npos) << message;
      EXPECT_NE(message.find(path), std::string::npos) << message;
    }
    EXPECT_EQ(read_bytes(path), before);
  };
  expect_write_error({{"x", torch::zeros({1})}, {"x", torch::zeros({1})}}, "duplicate tensor name 'x'");
  expect_write_error({{"", torch::zeros({1})}}, "empty name");
  expect_write_error({{"__metadata__", torch::zeros({1})}}, "__metadata__");
  expect_write_error({{"u", torch::Tensor()}}, "undefined");
  expect_write_error({{"c", torch::zeros({2}, torch::kComplexFloat)}}, "dtype");
  expect_write_error({{"bad\xff", torch::zeros({1})}}, "UTF-8");
  EXPECT_EQ(std::distance(fs::directory_iterator(dir.path()), fs::directory_iterator()), 1);
}

TEST(SafetensorsWrite, UnwritableFolderIsATensorFileError) {
  TempDir dir;
  const std::string path = dir.file("no/such/folder/w.safetensors");
  try {
    write_safetensors(path, {{"a", torch::zeros({2})}});
    FAIL() << "no exception";
  } catch (const TensorFileError& error) {
    EXPECT_NE(std::string(error.what()).find(path), std::string::npos) << error.what();
  }
}

TEST(SafetensorsRead, MissingFileAndFolderAreTensorFileErrors) {
  TempDir dir;
  for (const std::string& path : {dir.file("absent.safetensors"), dir.path()}) {
    try {
      read_safetensors(path);
      ADD_FAILURE() << "no exception for " << path;
    } catch (const TensorFileError& error) {
      EXPECT_NE(std::string(error.what()).find(path), std::string::npos) << error.what();
    }
  }
}

// ---- corrupt input ----------------------------------------------------------------------------

const Bytes kEightFloatBytes(8, 0);

TEST(SafetensorsCorrupt, TruncationAnywhereIsRejected) {
  const Bytes good = encode_safetensors({{"a", torch::ones({3})}, {"b", torch::arange(4)}}, {{"k", "v"}});
  ASSERT_TRUE(parse_error(good).empty());
  for (size_t size = 0; size < good.size(); ++size) {
    SCOPED_TRACE(size);
    const Bytes cut(good.begin(), good.begin() + static_cast<std::ptrdiff_t>(size));
    EXPECT_FALSE(parse_error(cut).empty());
  }
  expect_rejected(Bytes(good.begin(), good.begin() + 5), "too short");
  expect_rejected(Bytes(good.begin(), good.begin() + 20), "header length");
  expect_rejected(Bytes(good.begin(), good.end() - 1), "data");
  // The file reader reports truncation the same way.
  TempDir dir;
  const std::string path = dir.file("cut.safetensors");
  std::ofstream(path, std::ios::binary).write(reinterpret_cast<const char*>(good.data()), 30);
  try {
    read_safetensors(path);
    FAIL() << "no exception";
  } catch (const TensorFileError& error) {
    EXPECT_NE(std::string(error.what()).find(path), std::string::npos) << error.what();
    EXPECT_NE(std::string(error.what()).find("header length"), std::string::npos) << error.what();
  }
}

TEST(SafetensorsCorrupt, ByteFlipsInTheHeaderGiveOnlyTensorFileErrors) {
  const Bytes good = encode_safetensors({{"w", torch::ones({2, 2})}, {"flag", torch::tensor({true})}}, {{"k", "v"}});
  const size_t header_end = 8 + header_length_of(good);
  size_t rejected = 0;
  for (size_t i = 0; i < header_end; ++i) {
    for (const uint8_t mask : {uint8_t{0x01}, uint8_t{0x20}, uint8_t{0xff}}) {
      Bytes flipped = good;
      flipped[i] ^= mask;
      try {
        parse_safetensors(flipped.data(), flipped.size(), "flip");
      } catch (const TensorFileError&) {
        ++rejected;
      }  // any other exception fails the test
    }
  }
  // Most flips break the JSON or its consistency; a few (e.g. a letter of a metadata value) stay valid.
  EXPECT_GT(rejected, header_end * 2);
}

TEST(SafetensorsCorrupt, HeaderLengthBiggerThanTheFileOrTheLimit) {
  Bytes bytes = make_file("{}", {});
  ASSERT_TRUE(parse_error(bytes).empty());
  bytes[0] = 3;  // header length 3 > the 2 bytes that follow
  expect_rejected(bytes, "header length 3 is larger than the 2 bytes");
  Bytes huge = make_file("{}", {});
  huge[7] = 0x7f;
  expect_rejected(huge, "exceeds the limit");
  Bytes all_ones = make_file("{}", {});
  std::fill(all_ones.begin(), all_ones.begin() + 8, uint8_t{0xff});
  expect_rejected(all_ones, "exceeds the limit");
}

TEST(SafetensorsCorrupt, BadJson) {
  expect_rejected(make_file("", {}), "not valid JSON");
  expect_rejected(make_file("{\"a\": {", {}), "not valid JSON");
  expect_rejected(make_file("{\"a\": 1,}", {}), "not valid JSON");
  expect_rejected(make_file(std::string("{}\0", 3), {}), "NUL byte at offset 2");
  expect_rejected(make_file(std::string("{}\0{\"a\": 1}", 11), {}), "NUL byte");
  expect_rejected(make_file("{\"\xff\": 1}", {}), "not valid JSON");
  expect_rejected(make_file("[1, 2]", {}), "not a JSON object");
  expect_rejected(make_file("\"text\"", {}), "not a JSON object");
}

TEST(SafetensorsCorrupt, MissingAndIllTypedFields) {
  const Bytes data(8, 0);
  expect_rejected(make_file(R"({"a": 5})", data), "tensor 'a': header entry is not an object");
  expect_rejected(make_file(R"({"a": {"shape": [2], "data_offsets": [0, 8]}})", data), "missing field 'dtype'");
  expect_rejected(make_file(R"({"a": {"dtype": "F32", "data_offsets": [0, 8]}})", data), "missing field 'shape'");
  expect_rejected(make_file(R"({"a": {"dtype": "F32", "shape": [2]}})", data), "missing field 'data_offsets'");
  expect_rejected(make_file(R"({"a": {"dtype": 32, "shape": [2], "data_offsets": [0, 8]}})", data),
                  "'dtype' is not a string");
  expect_rejected(make_file(R"({"a": {"dtype": "F32", "shape": 2, "data_offsets": [0, 8]}})", data),
                  "'shape' is not an array");
  expect_rejected(make_file(R"({"a": {"dtype": "F32", "shape": ["2"], "data_offsets": [0, 8]}})", data),
                  "shape[0] is not a number");
  expect_rejected(make_file(R"({"a": {"dtype": "F32", "shape": [2.0], "data_offsets": [0, 8]}})", data),
                  "shape[0] is not an integer");
  expect_rejected(make_file(R"({"a": {"dtype": "F32", "shape": [2], "data_offsets": [0, 8, 9]}})", data),
                  "'data_offsets' is not an array [begin, end]");
  expect_rejected(make_file(R"({"a": {"dtype": "F32", "shape": [2], "data_offsets": {"b": 0}}})", data),
                  "'data_offsets' is not an array");
  expect_rejected(make_file(R"({"a": {"dtype": "F32", "shape": [2], "data_offsets": [0, 8], "crc": 1}})", data),
                  "unknown field 'crc'");
  expect_rejected(make_file(R"({"": {"dtype": "F32", "shape": [2], "data_offsets": [0, 8]}})", data), "empty name");
}

TEST(SafetensorsCorrupt, UnknownDtype) {
  const Bytes data(8, 0);
  expect_rejected(make_file(R"({"a": {"dtype": "F8_E4M3", "shape": [8], "data_offsets": [0, 8]}})", data),
                  "unsupported dtype 'F8_E4M3'");
  expect_rejected(make_file(R"({"a": {"dtype": "f32", "shape": [2], "data_offsets": [0, 8]}})", data),
                  "supported: F32, F64, F16, BF16, I64, I32, I16, I8, U8, BOOL");
}

TEST(SafetensorsCorrupt, NegativeAndOverflowingShapes) {
  const Bytes data(8, 0);
  expect_rejected(make_file(R"({"a": {"dtype": "F32", "shape": [-2], "data_offsets": [0, 8]}})", data),
                  "shape[0] is negative");
  expect_rejected(make_file(R"({"a": {"dtype": "F32", "shape": [1, -1], "data_offsets": [0, 8]}})", data),
                  "shape[1] is negative");
  expect_rejected(
      make_file(R"({"a": {"dtype": "U8", "shape": [4294967296, 4294967296], "data_offsets": [0, 8]}})", data),
      "overflows the element count");
  expect_rejected(make_file(R"({"a": {"dtype": "U8", "shape": [18446744073709551615], "data_offsets": [0, 8]}})",
                            data),
                  "too large");
  expect_rejected(make_file(R"({"a": {"dtype": "U8", "shape": [18446744073709551616], "data_offsets": [0, 8]}})",
                            data),
                  "out of range");
  expect_rejected(
      make_file(R"({"a": {"dtype": "I64", "shape": [2305843009213693952], "data_offsets": [0, 8]}})", data),
      "overflows the byte count");
  // Zero elements, but contiguous strides that would overflow int64.
  expect_rejected(
      make_file(R"({"a": {"dtype": "U8", "shape": [0, 4294967296, 4294967296], "data_offsets": [0, 0]}})", {}),
      "overflows");
  std::string deep = R"({"a": {"dtype": "U8", "shape": [)";
  for (int i = 0; i < 65; ++i) deep += (i ? ",1" : "1");
  expect_rejected(make_file(deep + R"(], "data_offsets": [0, 1]}})", Bytes(1, 0)), "rank 65 exceeds");
}

TEST(SafetensorsCorrupt, BadOffsets) {
  const Bytes data(8, 0);
  expect_rejected(make_file(R"({"a": {"dtype": "F32", "shape": [2], "data_offsets": [8, 0]}})", data),
                  "end 0 is before begin 8");
  expect_rejected(make_file(R"({"a": {"dtype": "F32", "shape": [2], "data_offsets": [0, 16]}})", data),
                  "run past the 8-byte data section");
  expect_rejected(make_file(R"({"a": {"dtype": "F32", "shape": [2], "data_offsets": [-8, 0]}})", data),
                  "data_offsets begin is negative");
  expect_rejected(make_file(R"({"a": {"dtype": "F32", "shape": [3], "data_offsets": [0, 8]}})", data),
                  "span 8 bytes but F32 [3] needs 12");
  expect_rejected(make_file(R"({"a": {"dtype": "F64", "shape": [2], "data_offsets": [0, 8]}})", data),
                  "needs 16");
}

TEST(SafetensorsCorrupt, RegionsMustTileTheDataSection) {
  const Bytes data(8, 0);
  // Overlap: both tensors claim bytes 0..4.
  expect_rejected(make_file(R"({"a": {"dtype": "F32", "shape": [1], "data_offsets": [0, 4]},
                                "b": {"dtype": "F32", "shape": [2], "data_offsets": [0, 8]}})",
                            data),
                  "overlaps");
  // Gap: bytes 0..4 belong to nobody.
  expect_rejected(make_file(R"({"a": {"dtype": "F32", "shape": [1], "data_offsets": [4, 8]}})", data), "gap");
  // Trailing bytes after the last tensor.
  expect_rejected(make_file(R"({"a": {"dtype": "F32", "shape": [1], "data_offsets": [0, 4]}})", data),
                  "trailing bytes");
  // Out-of-order regions that still tile are valid (header order is kept).
  const Bytes reordered = make_file(R"({"b": {"dtype": "F32", "shape": [1], "data_offsets": [4, 8]},
                                       "a": {"dtype": "F32", "shape": [1], "data_offsets": [0, 4]},
                                       "e": {"dtype": "F32", "shape": [0], "data_offsets": [4, 4]}})",
                                     data);
  const TensorFile file = parse_safetensors(reordered.data(), reordered.size(), "ordered");
  EXPECT_EQ(file.names, (std::vector<std::string>{"b", "a", "e"}));
}

TEST(SafetensorsCorrupt, DuplicateNamesAndKeys) {
  const Bytes data(8, 0);
  expect_rejected(make_file(R"({"a": {"dtype": "F32", "shape": [1], "data_offsets": [0, 4]},
                                "a": {"dtype": "F32", "shape": [1], "data_offsets": [4, 8]}})",
                            data),
                  "duplicate key 'a'");
  expect_rejected(make_file(R"({"a": {"dtype": "F32", "dtype": "F32", "shape": [2], "data_offsets": [0, 8]}})", data),
                  "duplicate key 'dtype'");
  expect_rejected(make_file(R"({"__metadata__": {"k": "1", "k": "2"}})", {}), "duplicate key 'k'");
}

TEST(SafetensorsCorrupt, MetadataMustHoldStrings) {
  expect_rejected(make_file(R"({"__metadata__": {"epoch": 3}})", {}), "metadata value of 'epoch' is not a string");
  expect_rejected(make_file(R"({"__metadata__": {"opts": {"a": "b"}}})", {}), "not a string");
  expect_rejected(make_file(R"({"__metadata__": ["a"]})", {}), "'__metadata__' is not an object");
  const Bytes ok = make_file(R"({"__metadata__": null})", {});
  EXPECT_TRUE(parse_error(ok).empty()) << parse_error(ok);
}

TEST(SafetensorsCorrupt, BoolBytesMustBeZeroOrOne) {
  Bytes bytes = encode_safetensors({{"mask", torch::tensor({true, false, true})}});
  ASSERT_TRUE(parse_error(bytes).empty());
  bytes[bytes.size() - 2] = 2;
  expect_rejected(bytes, "BOOL tensor 'mask' holds byte value 2 at element 1");
}

TEST(SafetensorsCorrupt, DataByteFlipsChangeValuesButNotTheStructure) {
  // safetensors has no checksum: a flipped data byte is read back as a different value.
  Bytes bytes = encode_safetensors({{"x", torch::zeros({2}, torch::kInt32)}});
  bytes.back() ^= 0x01;
  const TensorFile file = parse_safetensors(bytes.data(), bytes.size(), "mem");
  EXPECT_EQ(file.at("x")[1].item<int32_t>(), 1 << 24);
}

}  // namespace
}  // namespace endoddc::io
