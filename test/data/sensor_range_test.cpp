#include "endoddc/data/sensor_range.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <vector>

#include <gtest/gtest.h>

#include "endoddc/data/data_error.h"
#include "endoddc/data/sample_processing.h"

namespace endoddc::data {
namespace {

constexpr int64_t kHeight = 256, kWidth = 320;

// A valid, tilted surface 40..60 mm and a textured, unsaturated image (every pixel matchable).
DepthSample textured_frame(int64_t h = kHeight, int64_t w = kWidth) {
  DepthSample s;
  s.gt_depth_mm = (40.0 + 20.0 * torch::arange(w, torch::kFloat) / w).expand({1, h, w}).contiguous();
  Rng rng(7);
  s.rgb = torch::empty({3, h, w});
  auto a = s.rgb.accessor<float, 3>();
  for (int64_t y = 0; y < h; ++y)
    for (int64_t x = 0; x < w; ++x) {
      const float v = static_cast<float>(0.2 + 0.5 * rng.uniform());
      a[0][y][x] = a[1][y][x] = a[2][y][x] = v;
    }
  return s;
}

int64_t measured(const torch::Tensor& sparse) { return (sparse > 0).sum().item<int64_t>(); }

int64_t measured_with(SparsePattern pattern, int64_t count) {
  SparseSamplerOptions base;
  base.pattern = pattern;
  const auto frame = textured_frame();
  Rng rng(11);
  return measured(simulate_sparse_depth(frame, sensor_for_count(base, count, kHeight, kWidth), rng));
}

TEST(SensorRange, EveryPatternMeasuresAboutTheCountAskedFor) {
  for (const int64_t count : {50, 500, 5000, 50000}) {
    EXPECT_EQ(measured_with(SparsePattern::kUniform, count), count);
    EXPECT_EQ(measured_with(SparsePattern::kStereo, count), count);  // every pixel is matchable here
    // Grid and lattice counts come in whole rows and spacings: within a fifth of the target.
    for (const auto pattern : {SparsePattern::kGrid, SparsePattern::kSpots}) {
      const auto n = measured_with(pattern, count);
      EXPECT_NEAR(static_cast<double>(n), static_cast<double>(count), 0.2 * count)
          << to_string(pattern) << " at " << count;
    }
  }
}

TEST(SensorRange, GridCellsStaySquareAndStereoKeepsOnlyMatchablePixels) {
  SparseSamplerOptions grid;
  grid.pattern = SparsePattern::kGrid;
  const auto g = sensor_for_count(grid, 80, kHeight, kWidth);
  EXPECT_EQ(g.grid.rows * g.grid.cols, 80);  // 8 x 10 for a 4:5 frame
  EXPECT_EQ(g.grid.rows, 8);

  // A frame half saturated: stereo never measures in the highlight, and keeps `count` elsewhere.
  auto frame = textured_frame();
  frame.rgb.narrow(2, 0, kWidth / 2).fill_(1.0f);
  SparseSamplerOptions stereo;
  stereo.pattern = SparsePattern::kStereo;
  Rng rng(3);
  const auto s = simulate_sparse_depth(frame, sensor_for_count(stereo, 2000, kHeight, kWidth), rng);
  EXPECT_EQ(measured(s), 2000);
  EXPECT_EQ(measured(s.narrow(2, 0, kWidth / 2)), 0);
  // Asking for more than is matchable gives what there is, no more.
  Rng rng2(3);
  const auto all = simulate_sparse_depth(frame, sensor_for_count(stereo, kHeight * kWidth, kHeight, kWidth), rng2);
  EXPECT_LT(measured(all), kHeight * kWidth / 2);
  EXPECT_GT(measured(all), kHeight * kWidth / 3);
}

TEST(SensorRange, CountAtSizeKeepsSparseCountsAndSaturatesDenseOnes) {
  const int64_t camera = kHeight * kWidth, network = camera / 4;
  EXPECT_EQ(count_at_size(30, camera, network), 30);
  EXPECT_NEAR(static_cast<double>(count_at_size(500, camera, network)), 500.0, 5.0);
  const auto dense = count_at_size(60000, camera, network);
  EXPECT_GT(dense, network * 9 / 10);
  EXPECT_LE(dense, network);
  EXPECT_EQ(count_at_size(700, camera, camera), 700);  // no resize, no merging
  int64_t previous = 0;
  for (int64_t n = 10; n <= camera; n *= 2) {
    const auto here = count_at_size(n, camera, network);
    EXPECT_GE(here, previous);
    previous = here;
  }
}

TEST(SensorRange, DrawsCoverTheRangeAndEveryPattern) {
  SensorRange range;  // 30..60000 points, patterns 0.4 / 0.2 / 0.2 / 0.2, noise on half
  const int64_t draws = 2000;
  std::map<SparsePattern, int64_t> patterns;
  std::vector<double> log_counts;
  int64_t noisy = 0;
  Rng rng(5);
  for (int64_t i = 0; i < draws; ++i) {
    const auto s = draw_sensor(range, kHeight, kWidth, rng);  // the reference size: counts are as drawn
    ++patterns[s.pattern];
    if (s.noise) ++noisy;
    if (s.pattern == SparsePattern::kUniform) log_counts.push_back(std::log(static_cast<double>(s.uniform_count)));
    if (s.pattern == SparsePattern::kStereo) {
      EXPECT_GE(s.stereo.target_count, range.min_points);
      EXPECT_LE(s.stereo.target_count, range.max_points);
    }
  }
  EXPECT_NEAR(patterns[SparsePattern::kUniform] / static_cast<double>(draws), 0.4, 0.05);
  for (const auto p : {SparsePattern::kGrid, SparsePattern::kSpots, SparsePattern::kStereo}) {
    EXPECT_NEAR(patterns[p] / static_cast<double>(draws), 0.2, 0.04) << to_string(p);
  }
  EXPECT_NEAR(noisy / static_cast<double>(draws), 0.5, 0.05);
  // Log-uniform: the logs spread evenly between the bounds.
  std::sort(log_counts.begin(), log_counts.end());
  const double lo = std::log(30.0), hi = std::log(60000.0);
  EXPECT_LT(log_counts.front(), lo + 0.1 * (hi - lo));
  EXPECT_GT(log_counts.back(), hi - 0.1 * (hi - lo));
  EXPECT_NEAR(log_counts[log_counts.size() / 2], 0.5 * (lo + hi), 0.1 * (hi - lo));
}

TEST(SensorRange, SamplesDrawTheirOwnSensorReproducibly) {
  SampleProcessing processing;
  processing.sensor_range = SensorRange{};
  const auto frame = textured_frame(128, 160);
  auto sparse_of = [&](uint64_t index, uint64_t epoch) { return processing.apply(frame, index, epoch).sparse_depth_mm; };
  EXPECT_TRUE(torch::equal(sparse_of(3, 1), sparse_of(3, 1)));
  std::vector<int64_t> counts;
  for (uint64_t i = 0; i < 24; ++i) counts.push_back(measured(sparse_of(i, 1)));
  const auto [fewest, most] = std::minmax_element(counts.begin(), counts.end());
  EXPECT_GT(*most, 20 * *fewest);  // densities differ by orders of magnitude between samples
  EXPECT_FALSE(torch::equal(sparse_of(3, 1), sparse_of(3, 2)));  // a new epoch, a new sensor
}

TEST(SensorRange, RgbDropoutFlattensTheImageAfterTheSensorHasReadIt) {
  SampleProcessing keep;
  keep.sensor_range = SensorRange{};
  keep.sensor_range->uniform_weight = keep.sensor_range->grid_weight = keep.sensor_range->spots_weight = 0.0;
  SampleProcessing drop = keep;  // stereo only: the pattern that reads the texture
  drop.rgb_dropout = 1.0;
  const auto frame = textured_frame(128, 160);
  const auto kept = keep.apply(frame, 4, 1), dropped = drop.apply(frame, 4, 1);
  EXPECT_TRUE(torch::equal(kept.rgb, frame.rgb));
  EXPECT_GT(measured(kept.sparse_depth_mm), 0);
  EXPECT_TRUE(torch::equal(dropped.sparse_depth_mm, kept.sparse_depth_mm));  // drawn from the textured image
  const auto mean = frame.rgb.mean({1, 2}, /*keepdim=*/true);
  EXPECT_TRUE(torch::allclose(dropped.rgb, mean.expand_as(frame.rgb)));
  EXPECT_EQ(dropped.rgb.sizes(), frame.rgb.sizes());

  drop.rgb_dropout = 0.3;
  auto flattened = [&](uint64_t index, uint64_t epoch) {
    const auto rgb = drop.apply(frame, index, epoch).rgb;
    return (rgb.amax({1, 2}) == rgb.amin({1, 2})).all().item<bool>();
  };
  int64_t count = 0;
  const int64_t samples = 300;
  for (int64_t i = 0; i < samples; ++i) count += flattened(i, 2);
  EXPECT_NEAR(count / static_cast<double>(samples), 0.3, 0.08);
  for (uint64_t i = 0; i < 20; ++i) EXPECT_EQ(flattened(i, 3), flattened(i, 3));  // seeded per (epoch, index)
}

TEST(SensorRange, BadRangesAndCountsAreRefused) {
  SensorRange r;
  r.min_points = 0;
  EXPECT_THROW(r.validate(), DataError);
  r = {};
  r.max_points = 10;
  EXPECT_THROW(r.validate(), DataError);
  r = {};
  r.uniform_weight = r.grid_weight = r.spots_weight = r.stereo_weight = 0.0;
  EXPECT_THROW(r.validate(), DataError);
  r = {};
  r.noise_probability = 1.5;
  EXPECT_THROW(r.validate(), DataError);
  EXPECT_THROW(sensor_for_count({}, 0, kHeight, kWidth), DataError);
  EXPECT_THROW(parse_sparse_pattern("lidar"), DataError);
  for (const auto& name : sparse_pattern_names()) EXPECT_EQ(to_string(parse_sparse_pattern(name)), name);
}

}  // namespace
}  // namespace endoddc::data
