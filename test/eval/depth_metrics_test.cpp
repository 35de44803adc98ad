// The 11 depth metrics: golden parity with the reference DCMetric, known values, the accumulator
// and contract checks.
#include "endoddc/eval/depth_metrics.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cmath>
#include <string>

#include "endoddc/common/depth_constants.h"
#include "support/golden.h"

namespace endoddc::eval {
namespace {

using torch::indexing::Slice;

TEST(DepthMetricsGolden, MatchReference) {
  const auto file = test::load_golden("losses_metrics.safetensors");
  EXPECT_EQ(file.metadata.at("metrics_order"),
            "RMSE MAE iRMSE iMAE REL D1.25 D1.25^2 D1.25^3 D1.02 D1.05 D1.10");
  // The reference evaluated pred4[0] against gt[0].
  const auto pred = file.at("in.pred4").index({Slice(0, 1)});  // [1,1,H,W]
  const auto gt = file.at("in.gt").index({Slice(0, 1)});       // [1,1,H,W]
  const auto metrics = compute_depth_metrics(pred, gt).as_array();
  const auto& expected = file.at("out.metrics");
  ASSERT_EQ(expected.numel(), 11);
  const auto actual = torch::tensor(std::vector<double>(metrics.begin(), metrics.end()));
  test::expect_golden_close(actual, expected, test::kGoldenTolerance, "metrics");
  for (int i = 0; i < 11; ++i)
    test::expect_golden_close(actual.index({Slice(i, i + 1)}), expected.index({Slice(i, i + 1)}),
                              test::kGoldenTolerance,
                              std::string("metric ") + DepthMetrics::names()[i]);
  // The same image given as [H,W] and [1,H,W] gives identical results.
  EXPECT_EQ(compute_depth_metrics(pred[0][0], gt[0][0]).as_array(), metrics);
  EXPECT_EQ(compute_depth_metrics(pred[0], gt[0]).as_array(), metrics);
}

TEST(DepthMetrics, PerfectPrediction) {
  torch::manual_seed(7);
  auto gt = 5.0 + 90.0 * torch::rand({1, 1, 12, 16});
  gt.index_put_({torch::rand({1, 1, 12, 16}) < 0.25}, 0.0);
  // Invalid GT pixels are ignored whatever the prediction says there.
  const auto pred = torch::where(gt > 0, gt, torch::full_like(gt, 1000.0));
  const auto m = compute_depth_metrics(pred, gt);
  EXPECT_EQ(m.rmse, 0.0);
  EXPECT_EQ(m.mae, 0.0);
  EXPECT_EQ(m.irmse, 0.0);
  EXPECT_EQ(m.imae, 0.0);
  EXPECT_EQ(m.rel, 0.0);
  for (int i = 5; i < 11; ++i) EXPECT_EQ(m.as_array()[i], 1.0) << DepthMetrics::names()[i];
}

TEST(DepthMetrics, ConstantOffset) {
  // gt 10 mm on half the pixels, 20 mm on the other half; prediction 1 mm too far everywhere.
  auto gt = torch::full({8, 8}, 10.0);
  gt.index_put_({Slice(4, 8)}, 20.0);
  const auto pred = gt + 1.0;
  const auto m = compute_depth_metrics(pred, gt);
  EXPECT_NEAR(m.rmse, 1.0, 1e-6);
  EXPECT_NEAR(m.mae, 1.0, 1e-6);
  EXPECT_NEAR(m.rel, 0.5 * (1.0 / 10 + 1.0 / 20), 1e-7);
  const double inv_err = 0.5 * ((1.0 / 10 - 1.0 / 11) + (1.0 / 20 - 1.0 / 21));
  EXPECT_NEAR(m.imae, inv_err, 1e-7);
  const double inv_sq = 0.5 * (std::pow(1.0 / 10 - 1.0 / 11, 2) + std::pow(1.0 / 20 - 1.0 / 21, 2));
  EXPECT_NEAR(m.irmse, std::sqrt(inv_sq), 1e-7);
  // Ratios 1.1 (gt 10) and 1.05 (gt 20): strictly-below thresholds.
  EXPECT_EQ(m.delta_1_25, 1.0);
  EXPECT_EQ(m.delta_1_10, 0.5);  // 1.1 is not < 1.10, 1.05 is
  EXPECT_EQ(m.delta_1_05, 0.0);  // 1.05 is not < 1.05 (in float32 both round alike)
  EXPECT_EQ(m.delta_1_02, 0.0);
}

TEST(DepthMetrics, PredictionIsNotClampedAndInverseIgnoresNonPositive) {
  const auto gt = torch::full({1, 4}, 10.0f);
  const auto pred = torch::tensor({{10.0f, 10.0f, -2.0f, 0.0f}});
  const auto m = compute_depth_metrics(pred, gt);
  EXPECT_NEAR(m.mae, (12.0 + 10.0) / 4, 1e-6);  // -2 counts as -2, not 0
  // Inverse of a prediction <= threshold is 0: |0 − 1/10| for the last two pixels.
  EXPECT_NEAR(m.imae, 2 * 0.1 / 4, 1e-7);
  // A negative prediction gives a negative ratio, which the reference counts as within δ;
  // a zero prediction gives gt/ε, far outside.
  EXPECT_EQ(m.delta_1_02, 0.75);
}

TEST(DepthMetrics, ThresholdIsStrict) {
  const auto gt = torch::tensor({{kValidDepthThresholdMm, 50.0}}, torch::kFloat64);
  const auto pred = torch::tensor({{1000.0, 51.0}}, torch::kFloat64);
  EXPECT_NEAR(compute_depth_metrics(pred, gt).mae, 1.0, 1e-12);  // only the 50 mm pixel counts
}

TEST(DepthMetrics, NoValidPixelThrows) {
  EXPECT_THROW(compute_depth_metrics(torch::ones({4, 4}), torch::zeros({4, 4})), NoValidDepthError);
}

TEST(DepthMetrics, RejectsBadShapes) {
  EXPECT_THROW(compute_depth_metrics(torch::ones({4, 4}), torch::ones({4, 5})), c10::Error);
  EXPECT_THROW(compute_depth_metrics(torch::ones({2, 1, 4, 4}), torch::ones({2, 1, 4, 4})),
               c10::Error);  // a batch, not one image
  EXPECT_THROW(compute_depth_metrics(torch::ones({4}), torch::ones({4})), c10::Error);
  EXPECT_THROW(
      compute_depth_metrics(torch::ones({4, 4}, torch::kInt64), torch::ones({4, 4}, torch::kInt64)),
      c10::Error);
}

TEST(MetricsAccumulator, AveragesPerImage) {
  MetricsAccumulator acc;
  EXPECT_EQ(acc.count(), 0u);
  EXPECT_THROW(acc.mean(), NoValidDepthError);
  // Image A: 1 valid pixel off by 3; image B: 3 valid pixels off by 1. Per-image averaging gives
  // MAE (3 + 1) / 2 = 2 (a pixel-weighted mean would give 1.5).
  auto gt_a = torch::zeros({2, 2});
  gt_a[0][0] = 10.0;
  auto gt_b = torch::full({2, 2}, 10.0);
  gt_b[1][1] = 0.0;
  acc.add(compute_depth_metrics(gt_a + 3.0, gt_a));
  acc.add(compute_depth_metrics(gt_b + 1.0, gt_b));
  EXPECT_EQ(acc.count(), 2u);
  const auto mean = acc.mean();
  EXPECT_NEAR(mean.mae, 2.0, 1e-6);
  EXPECT_NEAR(mean.rmse, 2.0, 1e-6);
  EXPECT_NEAR(mean.delta_1_25, 0.5, 1e-12);  // 13/10 fails, 11/10 passes
}

TEST(DepthMetrics, NamesFollowTheReferenceOrder) {
  const auto& names = DepthMetrics::names();
  EXPECT_STREQ(names[0], "RMSE");
  EXPECT_STREQ(names[4], "REL");
  EXPECT_STREQ(names[5], "D1.25");
  EXPECT_STREQ(names[10], "D1.10");
  DepthMetrics m;
  m.rmse = 1;
  m.imae = 4;
  m.delta_1_10 = 11;
  const auto v = m.as_array();
  EXPECT_EQ(v[0], 1);
  EXPECT_EQ(v[3], 4);
  EXPECT_EQ(v[10], 11);
}

}  // namespace
}  // namespace endoddc::eval
