// The training loss on the published depth: what the pipeline's camera-resolution steps remove
// costs (almost) nothing, the samples' own pixels return their measurement, and the pixels between
// samples carry the loss.
#include "endoddc/train/deployed_depth.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <vector>

#include "endoddc/train/depth_losses.h"

namespace endoddc::train {
namespace {

constexpr double kMaxDepthMm = 100.0;
constexpr int64_t kHeight = 48, kWidth = 64;

// A tilted wall, 40 to ~58 mm, as a [2,1,H,W] batch (the second frame further away).
torch::Tensor tilted_wall() {
  const auto y = torch::arange(kHeight, torch::kFloat).view({kHeight, 1});
  const auto x = torch::arange(kWidth, torch::kFloat).view({1, kWidth});
  const auto wall = (40.0 + 0.15 * x + 0.1 * y).unsqueeze(0);  // [1,H,W]
  return torch::stack({wall, wall + 5.0});
}

// About one pixel in twelve measured, at seeded random positions.
torch::Tensor samples_of(const torch::Tensor& gt) {
  torch::manual_seed(7);
  const auto keep = torch::rand(gt.sizes()) < (1.0 / 12.0);
  return torch::where(keep, gt, torch::zeros_like(gt));
}

TEST(DeployedDepth, AnOffsetTheSamplesSeeCostsNothingThoughTheNetworksOwnLossChargesIt) {
  const auto gt = tilted_wall();
  const auto sparse = samples_of(gt);
  const auto off = gt + 3.0;  // the network 3 mm too far everywhere
  const auto raw = seq_l1_loss({off}, gt, kMaxDepthMm, 1.0).item<double>();
  EXPECT_NEAR(raw, 2 * 3.0, 1e-4);  // summed over the two frames
  // The correction moves the frame by the samples' residuals, so what is left is the pipeline's own
  // small error on a plane (past the samples' hull the fine detail leans on the nearest sample).
  EXPECT_LT(deployed_depth_loss(off, sparse, gt, kMaxDepthMm).item<double>(), 0.02 * raw);
  // A dent between samples is what the correction cannot see: it costs the deployed loss too.
  auto dented = off.clone();
  dented.index_put_({torch::indexing::Slice(), 0, torch::indexing::Slice(20, 28), torch::indexing::Slice(30, 40)},
                    gt.index({torch::indexing::Slice(), 0, torch::indexing::Slice(20, 28),
                              torch::indexing::Slice(30, 40)}) + 3.0 - 4.0);
  EXPECT_GT(deployed_depth_loss(dented, sparse, gt, kMaxDepthMm).item<double>(), 0.05);
}

TEST(DeployedDepth, SamplesReturnTheirMeasurementAndTheGradientReachesThePixelsBetweenThem) {
  const auto gt = tilted_wall();
  const auto sparse = samples_of(gt);
  torch::manual_seed(3);
  const auto depth = (gt + torch::randn(gt.sizes())).requires_grad_(true);
  const auto deployed = deployed_depth(depth, sparse);
  ASSERT_EQ(deployed.sizes(), gt.sizes());
  const auto measured = sparse > 0;
  EXPECT_TRUE(torch::equal(deployed.masked_select(measured), sparse.masked_select(measured)));

  deployed_depth_loss(depth, sparse, gt, kMaxDepthMm).backward();
  const auto grad = depth.grad().abs();
  // Between samples the network's depth reaches the output, so most of those pixels get a gradient.
  const auto between = grad.masked_select(measured.logical_not());
  EXPECT_GT((between > 0).to(torch::kFloat).mean().item<double>(), 0.5);
  EXPECT_TRUE(torch::isfinite(depth.grad()).all().item<bool>());
}

TEST(DeployedDepth, WithoutSamplesTheDepthIsTheNetworksAndShapesAreChecked) {
  const auto gt = tilted_wall();
  const auto depth = gt + 1.0;
  EXPECT_TRUE(torch::allclose(deployed_depth(depth, torch::zeros_like(gt)), depth));
  EXPECT_THROW(deployed_depth(depth, torch::zeros({2, 1, kHeight, kWidth - 1})), c10::Error);
  EXPECT_THROW(deployed_depth(depth[0], torch::zeros_like(gt[0])), c10::Error);
}

}  // namespace
}  // namespace endoddc::train
