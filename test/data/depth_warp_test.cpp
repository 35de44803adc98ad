#include "endoddc/data/depth_warp.h"

#include <algorithm>
#include <cmath>

#include <gtest/gtest.h>

#include "endoddc/data/sample_processing.h"

namespace endoddc::data {
namespace {

// A wall at 30 to 31 mm with a hole (0, no depth) in one corner.
torch::Tensor wall_depth(int64_t h = 48, int64_t w = 64) {
  torch::manual_seed(4);
  auto d = 30.0 + torch::rand({1, h, w});
  d.index_put_({0, torch::indexing::Slice(0, 5), torch::indexing::Slice(0, 5)}, 0.0);
  return d.contiguous();
}

TEST(DepthWarp, TheNeutralWarpKeepsTheDepthAndHolesStayHoles) {
  const auto depth = wall_depth();
  EXPECT_TRUE(torch::allclose(warp_depth(depth, DepthWarp{}), depth, 1e-6, 1e-6));
  Rng rng(9);
  const auto warped = warp_depth(depth, draw_depth_warp(rng));
  EXPECT_TRUE(torch::equal(warped == 0, depth == 0));
}

TEST(DepthWarp, OneBumpScalesItsCentreByItsGainAndLeavesTheFarSideAlone) {
  const int64_t h = 49, w = 49;  // odd, so the centre is a pixel
  const auto depth = torch::full({1, h, w}, 40.0);
  DepthWarp warp;
  warp.bumps.push_back({0.0, 0.0, 0.1, 0.05});
  const auto out = warp_depth(depth, warp);
  EXPECT_NEAR(out[0][h / 2][w / 2].item<double>(), 40.0 * std::exp(0.05), 1e-4);
  EXPECT_NEAR(out[0][0][0].item<double>(), 40.0, 1e-4);  // 14 radii away
  // Distances in half-heights (one pixel is 2 / (h - 1) of them, across the width too): one pixel
  // right of the centre and four below it, the bump's profile.
  const double pixel = 2.0 / (h - 1), r2 = 2.0 * 0.1 * 0.1;
  EXPECT_NEAR(out[0][h / 2][w / 2 + 1].item<double>(), 40.0 * std::exp(0.05 * std::exp(-pixel * pixel / r2)), 1e-4);
  EXPECT_NEAR(out[0][h / 2 + 4][w / 2].item<double>(), 40.0 * std::exp(0.05 * std::exp(-16 * pixel * pixel / r2)),
              1e-4);

  DepthWarp steep;  // far beyond the bound: clamped to it
  steep.bumps.push_back({0.0, 0.0, 0.3, 5.0});
  EXPECT_NEAR(warp_depth(depth, steep).max().item<double>(), 40.0 * std::exp(kMaxLogGain), 1e-3);
}

TEST(DepthWarp, DrawsStayInTheirRangesAndDiffer) {
  Rng rng(5);
  double lowest = 1, highest = -1;
  for (int i = 0; i < 500; ++i) {
    const auto warp = draw_depth_warp(rng);
    EXPECT_TRUE(warp.bumps.size() >= 1 && warp.bumps.size() <= 6) << warp.bumps.size();
    for (const auto& b : warp.bumps) {
      EXPECT_TRUE(std::abs(b.centre_x) <= 1.0 && std::abs(b.centre_y) <= 1.0);
      EXPECT_TRUE(b.radius >= 0.1 && b.radius < 0.5) << b.radius;
      EXPECT_TRUE(b.amplitude >= -0.08 && b.amplitude < 0.08) << b.amplitude;
      lowest = std::min(lowest, b.amplitude);
      highest = std::max(highest, b.amplitude);
    }
    EXPECT_TRUE(std::abs(warp.tilt_x) <= 0.05 && std::abs(warp.tilt_y) <= 0.05);
  }
  EXPECT_LT(lowest, -0.07);  // bulges and dents, across most of the range
  EXPECT_GT(highest, 0.07);
}

TEST(DepthWarp, SampleProcessingReshapesTheSurfaceAndTheSamplesFollowIt) {
  DepthSample frame;
  torch::manual_seed(3);
  frame.rgb = torch::rand({3, 48, 64});
  frame.gt_depth_mm = wall_depth();
  SampleProcessing plain;
  SampleProcessing warped = plain;
  warped.depth_warp = 1.0;
  const auto a = plain.apply(frame, 6, 2), b = warped.apply(frame, 6, 2);
  EXPECT_TRUE(torch::equal(a.rgb, b.rgb));  // the image as rendered
  EXPECT_FALSE(torch::allclose(a.gt_depth_mm, b.gt_depth_mm));
  // The same pixels are sampled, and each sample reads the reshaped surface (no noise here).
  const auto sampled = b.sparse_depth_mm > 0;
  EXPECT_TRUE(torch::equal(a.sparse_depth_mm > 0, sampled));
  EXPECT_GT(sampled.sum().item<int64_t>(), 100);
  EXPECT_TRUE(torch::equal(b.sparse_depth_mm.masked_select(sampled), b.gt_depth_mm.masked_select(sampled)));
  EXPECT_TRUE(torch::equal(b.gt_depth_mm, warped.apply(frame, 6, 2).gt_depth_mm));  // seeded per sample
  EXPECT_FALSE(torch::allclose(b.gt_depth_mm, warped.apply(frame, 7, 2).gt_depth_mm));

  warped.depth_warp = 0.5;
  int64_t reshaped = 0;
  const int64_t samples = 200;
  for (int64_t i = 0; i < samples; ++i)
    reshaped += !torch::equal(warped.apply(frame, i, 1).gt_depth_mm, plain.apply(frame, i, 1).gt_depth_mm);
  EXPECT_NEAR(reshaped / static_cast<double>(samples), 0.5, 0.1);
}

}  // namespace
}  // namespace endoddc::data
