// The parameter-fill rule and the tolerance check of the golden-test support (test/support/golden).
#include <gtest/gtest-spi.h>
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "support/golden.h"
#include "support/shared_paths.h"

namespace endoddc::test {
namespace {

nlohmann::json read_fill_examples() {
  std::ifstream in(golden_path("fill_examples.json"));
  EXPECT_TRUE(in.good()) << "cannot open " << golden_path("fill_examples.json");
  return nlohmann::json::parse(in);
}

TEST(Fnv1a64, UsesTheGoldenOffsetBasis) {
  // The golden files start from h = 1469598103934665603 (README), not the standard FNV-1a basis
  // 14695981039346656037: the empty string hashes to that basis, and the other values were
  // computed independently with that basis (and match fill_examples.json's hashes, checked below).
  EXPECT_EQ(fnv1a64(""), 1469598103934665603ULL);
  EXPECT_EQ(fnv1a64("a"), 0x44bd8ad473cd9906ULL);
  EXPECT_EQ(fnv1a64("foobar"), 0x88fad7c0a8ff07f2ULL);
  EXPECT_NE(fnv1a64("a"), 0xaf63dc4c8601ec8cULL);  // the standard FNV-1a value of "a"
}

TEST(GoldenFill, MatchesEveryFillExample) {
  const auto examples = read_fill_examples();
  ASSERT_TRUE(examples.is_array());
  ASSERT_FALSE(examples.empty());
  for (const auto& example : examples) {
    const auto name = example.at("name").get<std::string>();
    SCOPED_TRACE(name);
    EXPECT_EQ(std::to_string(fnv1a64(name)), example.at("fnv1a64").get<std::string>());

    const auto shape = example.at("shape").get<std::vector<int64_t>>();
    const auto value = golden_fill_value(name, shape);
    ASSERT_EQ(value.sizes().vec(), shape);
    ASSERT_EQ(value.scalar_type(), torch::kFloat32);
    const auto flat = value.flatten();
    const auto first = example.at("first_values_float32").get<std::vector<double>>();
    for (size_t j = 0; j < first.size(); ++j)
      EXPECT_EQ(flat[static_cast<int64_t>(j)].item<float>(), static_cast<float>(first[j]))
          << "element " << j;
    EXPECT_EQ(flat[-1].item<float>(),
              static_cast<float>(example.at("last_value_float32").get<double>()))
        << "last element";
  }
}

// A module with the name structure the fill rule cares about.
struct FillProbeImpl : torch::nn::Module {
  FillProbeImpl() {
    conv = register_module("conv", torch::nn::Conv2d(torch::nn::Conv2dOptions(3, 4, 3)));
    norm = register_module("norm", torch::nn::BatchNorm2d(4));
    offset_3x3 = register_parameter("offset_3x3", torch::arange(10, torch::kFloat32));
  }
  torch::nn::Conv2d conv{nullptr};
  torch::nn::BatchNorm2d norm{nullptr};
  torch::Tensor offset_3x3;
};
TORCH_MODULE(FillProbe);

TEST(GoldenFill, FillsParametersAndBuffersByFullName) {
  FillProbe probe;
  golden_fill(*probe, "prop_layer");
  EXPECT_TRUE(
      torch::equal(probe->conv->weight, golden_fill_value("prop_layer.conv.weight", {4, 3, 3, 3})));
  EXPECT_TRUE(torch::equal(probe->conv->bias, golden_fill_value("prop_layer.conv.bias", {4})));
  EXPECT_TRUE(torch::equal(probe->norm->weight, golden_fill_value("prop_layer.norm.weight", {4})));
  EXPECT_TRUE(torch::equal(probe->norm->running_var,
                           golden_fill_value("prop_layer.norm.running_var", {4})));
  EXPECT_TRUE(torch::equal(probe->norm->running_mean,
                           golden_fill_value("prop_layer.norm.running_mean", {4})));
  // Untouched: the batch counter and the fixed DySPN offsets.
  EXPECT_EQ(probe->norm->num_batches_tracked.item<int64_t>(), 0);
  EXPECT_TRUE(torch::equal(probe->offset_3x3, torch::arange(10, torch::kFloat32)));
  EXPECT_TRUE(probe->conv->weight.requires_grad());
}

TEST(GoldenFill, EmptyPrefixUsesLocalNamesAndOffsetIsFilledElsewhere) {
  FillProbe probe;
  golden_fill(*probe, "");
  EXPECT_TRUE(torch::equal(probe->conv->weight, golden_fill_value("conv.weight", {4, 3, 3, 3})));
  // Only the full name prop_layer.offset_3x3 is exempt.
  EXPECT_TRUE(torch::equal(probe->offset_3x3, golden_fill_value("offset_3x3", {10})));
}

TEST(GoldenFill, LeafRulesGiveTheirRanges) {
  const auto var = golden_fill_value("a.running_var", {1000});
  EXPECT_GE(var.min().item<float>(), 1.0f);
  EXPECT_LE(var.max().item<float>(), 1.5f);
  const auto mean = golden_fill_value("a.running_mean", {1000});
  EXPECT_LE(mean.abs().max().item<float>(), 0.1f);
  const auto pos = golden_fill_value("a.pos_embed3", {1, 50, 20});
  EXPECT_LE(pos.abs().max().item<float>(), 0.02f);
  EXPECT_GT(pos.abs().max().item<float>(), 0.019f);
  const auto conv = golden_fill_value("a.weight", {8, 6, 1, 1});  // fan_in 6: bound 1
  EXPECT_LE(conv.abs().max().item<float>(), 1.0f);
  EXPECT_GT(conv.abs().max().item<float>(), 0.9f);
  const auto norm = golden_fill_value("a.weight", {1000});
  EXPECT_GE(norm.min().item<float>(), 0.9f);
  EXPECT_LE(norm.max().item<float>(), 1.1f);
  const auto bias = golden_fill_value("a.bias", {1000});
  EXPECT_LE(bias.abs().max().item<float>(), 0.05f);
  EXPECT_GT(bias.abs().max().item<float>(), 0.049f);
}

TEST(ExpectGoldenClose, AcceptsWithinAndRejectsBeyondTheBound) {
  const auto expected = torch::tensor({10.0f, -20.0f, 5.0f});  // bound = 1e-4 * 20 = 2e-3
  expect_golden_close(expected + 1.5e-3, expected, kGoldenTolerance, "within");
  EXPECT_NONFATAL_FAILURE(expect_golden_close(expected + torch::tensor({0.0f, 2.5e-3f, 0.0f}),
                                              expected, kGoldenTolerance, "beyond"),
                          "at [1]");
  // Below max|expected| = 1 the bound is absolute.
  const auto small = torch::tensor({1e-3f});
  expect_golden_close(small + 9e-5, small, kGoldenTolerance, "absolute");
  EXPECT_NONFATAL_FAILURE(expect_golden_close(small + 2e-4, small, kGoldenTolerance, "absolute"),
                          "exceeds bound");
}

TEST(ExpectGoldenClose, RejectsShapeMismatchAndNaN) {
  EXPECT_FATAL_FAILURE(
      expect_golden_close(torch::zeros({2, 3}), torch::zeros({3, 2}), kGoldenTolerance, "shape"),
      "shapes differ");
  EXPECT_NONFATAL_FAILURE(
      expect_golden_close(torch::tensor({NAN}), torch::tensor({0.0f}), kGoldenTolerance, "nan"),
      "exceeds bound");
}

}  // namespace
}  // namespace endoddc::test
