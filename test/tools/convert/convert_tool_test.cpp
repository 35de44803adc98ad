// endoddc_convert's logic: conversion of a torch.save file, inspection, and failures.
#include "convert/convert_tool.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <torch/serialize.h>

#include "endoddc/io/state_dict.h"
#include "endoddc/model/model_options_io.h"
#include "endoddc/model/model_weights.h"
#include "support/shared_paths.h"

namespace endoddc::tools {
namespace {

using namespace io;
using model::kModelOptionsMetadataKey;

namespace fs = std::filesystem;

class ConvertToolTest : public ::testing::Test {
 protected:
  void SetUp() override {
    folder_ = fs::temp_directory_path() / ("endoddc_convert_" + std::to_string(::getpid()));
    fs::create_directories(folder_);
  }
  void TearDown() override { fs::remove_all(folder_); }
  std::string path(const std::string& name) const { return (folder_ / name).string(); }
  std::string write_text(const std::string& name, const std::string& text) const {
    std::ofstream(path(name)) << text;
    return path(name);
  }
  // A checkpoint laid out as the reference training script saves it, minus the Python objects.
  std::string write_checkpoint(const std::string& name) const {
    c10::impl::GenericDict net(c10::StringType::get(), c10::TensorType::get());
    net.insert("module.backbone.conv1_rgb.0.weight", weight_);
    net.insert("module.backbone.bn.num_batches_tracked", torch::tensor(int64_t{5}));
    c10::impl::GenericDict checkpoint(c10::StringType::get(), c10::AnyType::get());
    checkpoint.insert("epoch", int64_t{7});
    checkpoint.insert("net", net);
    const std::vector<char> bytes = torch::pickle_save(checkpoint);
    std::ofstream(path(name), std::ios::binary).write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    return path(name);
  }
  // Converts the reference-layout checkpoint to weights.safetensors; the test adds the options.
  ConvertRequest conversion() const {
    ConvertRequest request;
    request.input = write_checkpoint("ckpt.pt");
    request.output = path("weights.safetensors");
    return request;
  }
  int run(const ConvertRequest& request) {
    out_.str("");
    err_.str("");
    return run_convert(request, out_, err_);
  }

  fs::path folder_;
  torch::Tensor weight_ = torch::randn({48, 3, 3, 3});
  std::ostringstream out_, err_;
};

TEST_F(ConvertToolTest, ConvertsACheckpointWithModelOptions) {
  ConvertRequest request = conversion();
  request.metadata_json = write_text("options.json", "{\n  \"preset\": \"paper\",\n  \"gru_iters\": 5\n}\n");
  ASSERT_EQ(run(request), 0) << err_.str();
  EXPECT_NE(out_.str().find("wrote 2 tensors"), std::string::npos) << out_.str();

  const TensorFile file = read_safetensors(request.output);
  EXPECT_EQ(file.names,
            (std::vector<std::string>{"backbone.conv1_rgb.0.weight", "backbone.bn.num_batches_tracked"}));
  EXPECT_TRUE(torch::equal(file.at("backbone.conv1_rgb.0.weight"), weight_));
  EXPECT_EQ(file.at("backbone.bn.num_batches_tracked").item<int64_t>(), 5);
  EXPECT_EQ(file.metadata.at(kSourceMetadataKey), "ckpt.pt");
  EXPECT_EQ(file.metadata.at(kModelOptionsMetadataKey), R"({"preset":"paper","gru_iters":5})");
  EXPECT_EQ(file.metadata.size(), 2u);
}

// A model YAML is resolved as the trainer resolves it (preset, then overrides) and stored whole,
// so a stored schedule is the file's, not a hand-written copy of every field.
TEST_F(ConvertToolTest, StoresTheModelOptionsAModelYamlResolvesTo) {
  ConvertRequest request = conversion();
  request.model_options_of = write_text("model.yaml", "preset: tiny\ngru_iters: 3\ndiffusion:\n  sampling_steps: 1\n");
  ASSERT_EQ(run(request), 0) << err_.str();
  EXPECT_NE(out_.str().find("with model options from " + request.model_options_of), std::string::npos) << out_.str();
  const TensorFile file = read_safetensors(request.output);
  const auto stored = model::model_options_from_string(file.metadata.at(kModelOptionsMetadataKey));
  auto expected = model::preset("tiny");
  expected.gru_iters = 3;
  expected.diffusion.sampling_steps = 1;
  EXPECT_EQ(file.metadata.at(kModelOptionsMetadataKey), model::model_options_to_json(expected));
  EXPECT_EQ(stored.gru_iters, 3);
  EXPECT_EQ(stored.diffusion.sampling_steps, 1);

  request.metadata_json = write_text("options.json", "{\"preset\": \"tiny\"}");
  EXPECT_EQ(run(request), 1);
  EXPECT_NE(err_.str().find("give one"), std::string::npos) << err_.str();
}

TEST_F(ConvertToolTest, ConvertsWithoutModelOptions) {
  ConvertRequest request = conversion();
  ASSERT_EQ(run(request), 0) << err_.str();
  const TensorFile file = read_safetensors(request.output);
  EXPECT_EQ(file.metadata, (std::map<std::string, std::string>{{"source", "ckpt.pt"}}));
}

TEST_F(ConvertToolTest, InspectListsTensorsAndMetadata) {
  const std::string file_path = path("w.safetensors");
  write_safetensors(file_path, {{"a.weight", torch::zeros({64, 192, 1, 5})}, {"n", torch::tensor(int64_t{1})}},
                    {{"model_options", "{}"}, {"source", "ckpt.pt"}});
  ConvertRequest request;
  request.inspect = file_path;
  ASSERT_EQ(run(request), 0) << err_.str();
  const std::string text = out_.str();
  EXPECT_EQ(text, "file: " + file_path +
                      "\ntensors: 2 (245768 bytes)\nmetadata: 2 entries\n  model_options: {}\n  source: ckpt.pt\n"
                      "a.weight\tF32\t[64, 192, 1, 5]\nn\tI64\t[]\n");
}

TEST_F(ConvertToolTest, InspectReadsCheckpointsAndGoldenFiles) {
  ConvertRequest request;
  request.inspect = write_checkpoint("ckpt.pt");
  ASSERT_EQ(run(request), 0) << err_.str();
  EXPECT_NE(out_.str().find("backbone.conv1_rgb.0.weight\tF32\t[48, 3, 3, 3]\n"), std::string::npos) << out_.str();
  request.inspect = test::golden_path("sepconvgru.safetensors");
  ASSERT_EQ(run(request), 0) << err_.str();
  EXPECT_NE(out_.str().find("module: update_block.gru"), std::string::npos) << out_.str();
}

TEST_F(ConvertToolTest, ListsTheParametersOfAPreset) {
  ConvertRequest request;
  request.list_parameters_of = "tiny";
  ASSERT_EQ(run(request), 0) << err_.str();
  EXPECT_EQ(out_.str().rfind("backbone.conv1_rgb.0.weight\t[8, 3, 3, 3]\n", 0), 0u) << out_.str().substr(0, 200);
  EXPECT_NE(out_.str().find("lrdm.conv1x1.bias\t[1]\n"), std::string::npos);
}

TEST_F(ConvertToolTest, FailuresExitNonZeroWithAMessage) {
  const auto expect_failure = [&](const ConvertRequest& request, const std::string& fragment) {
    EXPECT_EQ(run(request), 1);
    EXPECT_NE(err_.str().find("endoddc_convert: error: "), std::string::npos) << err_.str();
    EXPECT_NE(err_.str().find(fragment), std::string::npos) << err_.str();
  };
  ConvertRequest nothing;
  expect_failure(nothing, "nothing to do");

  ConvertRequest both;
  both.input = write_checkpoint("ckpt.pt");
  both.output = path("out.safetensors");
  both.inspect = both.input;
  expect_failure(both, "cannot be combined");

  ConvertRequest list_and_inspect;
  list_and_inspect.list_parameters_of = "tiny";
  list_and_inspect.inspect = both.input;
  expect_failure(list_and_inspect, "cannot be combined");

  ConvertRequest unknown_preset;
  unknown_preset.list_parameters_of = "huge";
  expect_failure(unknown_preset, "neither a model preset");

  ConvertRequest no_output;
  no_output.input = both.input;
  expect_failure(no_output, "needs both --input and --output");

  ConvertRequest missing_input;
  missing_input.input = path("absent.pt");
  missing_input.output = path("out.safetensors");
  expect_failure(missing_input, "absent.pt");

  ConvertRequest bad_options;
  bad_options.input = both.input;
  bad_options.output = path("out.safetensors");
  bad_options.metadata_json = write_text("bad.json", "{\"preset\": ");
  expect_failure(bad_options, "does not parse");
  bad_options.metadata_json = write_text("list.json", "[1, 2]");
  expect_failure(bad_options, "must be an object");
  EXPECT_FALSE(fs::exists(path("out.safetensors")));

  ConvertRequest legacy;
  legacy.inspect = write_text("legacy.pt", std::string("\x80\x02\x8a\x0a", 4));
  expect_failure(legacy, "legacy (pre-zip) torch.save format");

  ConvertRequest corrupt;
  corrupt.inspect = write_text("corrupt.safetensors", "garbage that is not a tensor file");
  expect_failure(corrupt, "corrupt.safetensors");
}

// --average: the weight average of fine-tunes from one start (the shipped model's eighth and tenth
// stages). Float tensors become the mean of every file's, step counters stay the input's, and files
// of another network are refused.
TEST_F(ConvertToolTest, AveragesWeightFilesOfOneNetwork) {
  const auto counter_a = torch::tensor(int64_t{5}), counter_b = torch::tensor(int64_t{9});
  const auto a = torch::randn({4, 3}), b = torch::randn({4, 3}), c = torch::randn({4, 3});
  auto file = [&](const std::string& name, const torch::Tensor& weight, const torch::Tensor& counter) {
    write_safetensors(path(name), {{"conv.weight", weight}, {"bn.num_batches_tracked", counter}}, {});
    return path(name);
  };
  ConvertRequest request;
  request.input = file("a.safetensors", a, counter_a);
  request.average = {file("b.safetensors", b, counter_b), file("c.safetensors", c, counter_b)};
  request.output = path("mean.safetensors");
  request.model_options_of = "tiny";
  ASSERT_EQ(run(request), 0) << err_.str();
  EXPECT_NE(out_.str().find("averaged with 2 more"), std::string::npos) << out_.str();
  const TensorFile mean = read_safetensors(request.output);
  EXPECT_TRUE(torch::allclose(mean.at("conv.weight"), (a + b + c) / 3.0, 1e-6, 1e-6));
  EXPECT_FALSE(torch::allclose(mean.at("conv.weight"), a));
  EXPECT_EQ(mean.at("bn.num_batches_tracked").item<int64_t>(), 5);
  EXPECT_EQ(mean.metadata.count(kModelOptionsMetadataKey), 1u);

  request.average = {file("wide.safetensors", torch::randn({4, 4}), counter_b)};
  EXPECT_EQ(run(request), 1);
  EXPECT_NE(err_.str().find("conv.weight is F32 [4, 4]"), std::string::npos) << err_.str();
  write_safetensors(path("other.safetensors"), {{"fc.weight", a}, {"bn.num_batches_tracked", counter_b}}, {});
  request.average = {path("other.safetensors")};
  EXPECT_EQ(run(request), 1);
  EXPECT_NE(err_.str().find("has no tensor conv.weight"), std::string::npos) << err_.str();
}

}  // namespace
}  // namespace endoddc::tools
