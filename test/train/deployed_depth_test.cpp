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

// In units of the nearest fill's error a frame's loss does not depend on its scale in mm: the same
// scene half as far (every depth halved) costs the same, where in mm its L1 halves and its L2 falls
// to a quarter. A frame of dense samples, whose baseline error is small, counts as much as one of
// sparse samples.
TEST(DeployedDepth, RelativeToTheNearestFillTheLossIsTheSameAtEveryScale) {
  const auto gt = tilted_wall();
  const auto sparse = samples_of(gt);
  torch::manual_seed(5);
  const auto depth = gt + torch::randn(gt.sizes());
  constexpr double kTinyFloorMm = 1e-6;
  const auto relative = deployed_depth_loss(depth, sparse, gt, kMaxDepthMm, kTinyFloorMm).item<double>();
  const auto relative_half = deployed_depth_loss(0.5 * depth, 0.5 * sparse, 0.5 * gt, kMaxDepthMm, kTinyFloorMm).item<double>();
  EXPECT_NEAR(relative_half, relative, 1e-3 * relative);
  // Still a loss: twice the network's error costs more.
  const auto worse = deployed_depth_loss(gt + 2.0 * (depth - gt), sparse, gt, kMaxDepthMm, kTinyFloorMm).item<double>();
  EXPECT_GT(worse, 1.5 * relative);
  const auto absolute = deployed_depth_loss(depth, sparse, gt, kMaxDepthMm).item<double>();
  const auto absolute_half = deployed_depth_loss(0.5 * depth, 0.5 * sparse, 0.5 * gt, kMaxDepthMm).item<double>();
  EXPECT_LT(absolute_half, 0.6 * absolute);
}

// A floor above every error divides each frame's L1 by it and its L2 by its square, so the loss is
// the mm one's parts over the floor: the floor keeps a frame whose baseline is (nearly) exact from
// weighing without bound. A negative floor is an error.
TEST(DeployedDepth, TheRelativeFloorBoundsTheWeightOfANearlyExactBaseline) {
  const auto gt = tilted_wall();
  const auto sparse = samples_of(gt);
  torch::manual_seed(6);
  const auto depth = gt + torch::randn(gt.sizes());
  const std::vector<torch::Tensor> deployed{deployed_depth(depth, sparse)};
  const auto l1 = seq_l1_loss(deployed, gt, kMaxDepthMm, 1.0).item<double>();
  const auto l2 = seq_l2_loss(deployed, gt, kMaxDepthMm, 1.0).item<double>();
  constexpr double kFloorMm = 1000.0;
  EXPECT_NEAR(deployed_depth_loss(depth, sparse, gt, kMaxDepthMm, kFloorMm).item<double>(),
              l1 / kFloorMm + l2 / (kFloorMm * kFloorMm), 1e-4 * l1 / kFloorMm);
  EXPECT_THROW(deployed_depth_loss(depth, sparse, gt, kMaxDepthMm, -1.0), c10::Error);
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
