#include "endoddc/data/relighting.h"

#include <algorithm>
#include <cmath>

#include <gtest/gtest.h>

#include "endoddc/data/sample_processing.h"

namespace endoddc::data {
namespace {

// A grey, textured image that stays clear of 0 and 1, so that no gain below saturates it.
torch::Tensor textured_rgb(int64_t h = 48, int64_t w = 64) {
  torch::manual_seed(3);
  return (0.15 + 0.2 * torch::rand({1, h, w})).expand({3, h, w}).contiguous();
}

TEST(Relighting, TheNeutralLightKeepsTheImageAndTheExposureScalesIt) {
  const auto rgb = textured_rgb();
  EXPECT_TRUE(torch::allclose(relight(rgb, Relighting{}), rgb, 1e-6, 1e-6));
  Relighting dim;
  dim.exposure = 0.5;
  EXPECT_TRUE(torch::allclose(relight(rgb, dim), rgb * 0.5, 1e-6, 1e-6));
  Relighting red;
  red.channel = {1.2, 1.0, 1.0};
  const auto reddened = relight(rgb, red);
  EXPECT_TRUE(torch::allclose(reddened[0], rgb[0] * 1.2, 1e-6, 1e-6));
  EXPECT_TRUE(torch::allclose(reddened[1], rgb[1], 1e-6, 1e-6));
  Relighting gamma;
  gamma.gamma = 1.3;
  EXPECT_TRUE(torch::allclose(relight(rgb, gamma), rgb.pow(1.3), 1e-5, 1e-6));
}

TEST(Relighting, TheGainFieldDependsOnThePixelNotOnTheContent) {
  // The texture survives: relit / original is the same field for a textured and a flat image.
  Relighting light;
  light.tilt_x = 0.4;
  light.tilt_y = -0.3;
  light.curvature = -0.4;
  light.centre_x = 0.3;
  light.centre_y = -0.2;
  const auto rgb = textured_rgb();
  const auto flat = torch::full_like(rgb, 0.25);
  const auto gain_textured = relight(rgb, light) / rgb, gain_flat = relight(flat, light) / flat;
  EXPECT_TRUE(torch::allclose(gain_textured, gain_flat, 1e-4, 1e-5));
  // Brightest near the drawn centre (curvature < 0) and smooth: neighbours differ by little.
  const auto field = gain_flat[0];
  const int64_t h = field.size(0), w = field.size(1);
  const auto peak = field.argmax().item<int64_t>();
  EXPECT_NEAR(static_cast<double>(peak % w) / (w - 1) * 2 - 1, 0.3 + 0.4 / (2 * 0.4), 0.1);  // tilt shifts the peak
  EXPECT_LT((field.slice(1, 1) / field.slice(1, 0, w - 1)).log().abs().max().item<double>(), 0.08);
  EXPECT_LT((field.slice(0, 1) / field.slice(0, 0, h - 1)).log().abs().max().item<double>(), 0.08);
  // Saturation is clamped, not wrapped.
  light.exposure = 50.0;
  const auto blown = relight(rgb, light);
  EXPECT_LE(blown.max().item<double>(), 1.0);
  EXPECT_GE(blown.min().item<double>(), 0.0);
}

TEST(Relighting, DrawsStayInTheirRangesAndDiffer) {
  Rng rng(5);
  double lowest = 10, highest = 0;
  for (int i = 0; i < 500; ++i) {
    const auto l = draw_relighting(rng);
    EXPECT_GE(l.exposure, 0.5);
    EXPECT_LT(l.exposure, 2.0);
    EXPECT_GE(l.gamma, 0.7);
    EXPECT_LT(l.gamma, 1.4);
    for (const double c : l.channel) EXPECT_TRUE(c >= 0.85 && c < 1.15) << c;
    EXPECT_TRUE(l.tilt_x >= -0.5 && l.tilt_x < 0.5 && l.tilt_y >= -0.5 && l.tilt_y < 0.5);
    EXPECT_TRUE(l.curvature >= -0.5 && l.curvature < 0.2);
    EXPECT_TRUE(std::abs(l.centre_x) <= 0.7 && std::abs(l.centre_y) <= 0.7);
    lowest = std::min(lowest, l.exposure);
    highest = std::max(highest, l.exposure);
  }
  EXPECT_GT(highest / lowest, 3.0);  // the draws span most of the 4x range
}

TEST(Relighting, SampleProcessingRelightsTheImageOnlySeededPerSample) {
  DepthSample frame;
  frame.rgb = textured_rgb();
  frame.gt_depth_mm = (30.0 + torch::rand({1, 48, 64})).contiguous();
  SampleProcessing plain;
  SampleProcessing lit = plain;
  lit.relight = 1.0;
  const auto a = plain.apply(frame, 6, 2), b = lit.apply(frame, 6, 2);
  EXPECT_FALSE(torch::allclose(a.rgb, b.rgb));
  EXPECT_TRUE(torch::equal(a.sparse_depth_mm, b.sparse_depth_mm));  // the same sensor draw
  EXPECT_TRUE(torch::equal(a.gt_depth_mm, b.gt_depth_mm));
  EXPECT_TRUE(torch::equal(b.rgb, lit.apply(frame, 6, 2).rgb));
  EXPECT_FALSE(torch::allclose(b.rgb, lit.apply(frame, 7, 2).rgb));

  lit.relight = 0.5;
  int64_t relit = 0;
  const int64_t samples = 200;
  for (int64_t i = 0; i < samples; ++i) relit += !torch::equal(lit.apply(frame, i, 1).rgb, frame.rgb);
  EXPECT_NEAR(relit / static_cast<double>(samples), 0.5, 0.1);
}

}  // namespace
}  // namespace endoddc::data
