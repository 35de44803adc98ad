// Masked-mean downsampling of sparse / GT depth: golden parity and known values.
#include "endoddc/train/depth_downsample.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include "support/golden.h"

namespace endoddc::train {
namespace {

TEST(MaskedMeanDownsampleGolden, MatchesReference) {
  const auto file = test::load_golden("sparse_downsample.safetensors");
  const auto low = masked_mean_downsample(file.at("in.sparse_depth"), 4);
  test::expect_golden_close(low.depth, file.at("out.depth_quarter"), test::kGoldenTolerance,
                            "depth_quarter");
  test::expect_golden_close(low.valid, file.at("out.valid_quarter"), test::kGoldenTolerance,
                            "valid_quarter");
}

TEST(MaskedMeanDownsample, MeanOfValidSamplesOnly) {
  // One 2x2 cell with samples 4 and 8 (and two empty pixels), one cell without any sample.
  const auto depth =
      torch::tensor({{4.0f, 0.0f, 0.0f, 0.0f}, {0.0f, 8.0f, 0.0f, 0.0f}}).view({1, 1, 2, 4});
  const auto low = masked_mean_downsample(depth, 2);
  EXPECT_TRUE(torch::allclose(low.depth, torch::tensor({6.0f, 0.0f}).view({1, 1, 1, 2})));
  EXPECT_TRUE(torch::equal(low.valid, torch::tensor({1.0f, 0.0f}).view({1, 1, 1, 2})));
  EXPECT_EQ(low.depth.scalar_type(), torch::kFloat32);
}

TEST(MaskedMeanDownsample, ExplicitMaskExcludesInvalidValues) {
  const auto depth = torch::tensor({5.0f, 100.0f, 7.0f, 100.0f}).view({1, 1, 2, 2});
  const auto valid = torch::tensor({true, false, true, false}).view({1, 1, 2, 2});
  const auto low = masked_mean_downsample(depth, valid, 2);
  EXPECT_FLOAT_EQ(low.depth.item<float>(), 6.0f);
  EXPECT_EQ(low.valid.item<float>(), 1.0f);
}

TEST(MaskedMeanDownsample, GradientIsFinite) {
  torch::manual_seed(9);
  auto depth = torch::rand({2, 1, 8, 8});
  depth.index_put_({depth < 0.6}, 0.0);
  depth.requires_grad_(true);
  const auto low = masked_mean_downsample(depth, depth.detach() > 0, 4);
  low.depth.sum().backward();
  EXPECT_TRUE(torch::isfinite(depth.grad()).all().item<bool>());
  EXPECT_EQ(depth.grad().index({depth.detach() == 0}).abs().sum().item<float>(), 0.0f);
}

TEST(MaskedMeanDownsample, RejectsBadInputs) {
  EXPECT_THROW(masked_mean_downsample(torch::ones({1, 1, 6, 8}), 4), c10::Error);
  EXPECT_THROW(masked_mean_downsample(torch::ones({1, 6, 8}), 2), c10::Error);
  EXPECT_THROW(masked_mean_downsample(torch::ones({1, 1, 8, 8}), torch::ones({1, 1, 8, 4}), 2),
               c10::Error);
  EXPECT_THROW(masked_mean_downsample(torch::ones({1, 1, 8, 8}), 0), c10::Error);
}

}  // namespace
}  // namespace endoddc::train
