#include "endoddc/data/sparse_sampling.h"

#include <gtest/gtest.h>

#include "endoddc/data/data_error.h"

namespace endoddc::data {
namespace {

// A depth map with an invalid band: 10 + (x + y) / 10 mm, rows 20..29 invalid.
torch::Tensor make_gt(int64_t h = 60, int64_t w = 80) {
  auto gt = torch::zeros({1, h, w});
  auto a = gt.accessor<float, 3>();
  for (int64_t y = 0; y < h; ++y)
    for (int64_t x = 0; x < w; ++x) a[0][y][x] = (y >= 20 && y < 30) ? 0.0f : 10.0f + (x + y) / 10.0f;
  return gt;
}

int64_t count(const torch::Tensor& t) { return (t > 0).sum().item<int64_t>(); }

// Every measurement is at a valid GT pixel and equals the GT there.
void expect_exact(const torch::Tensor& sparse, const torch::Tensor& gt) {
  const auto m = sparse > 0;
  EXPECT_TRUE(torch::all(gt.masked_select(m) > kValidDepthThresholdMm).item<bool>());
  EXPECT_TRUE(torch::equal(sparse.masked_select(m), gt.masked_select(m)));
  EXPECT_TRUE(torch::all((sparse == 0) | m).item<bool>());
}

TEST(SparseSampling, UniformKeepsExactlyNValidPixels) {
  const auto gt = make_gt();
  Rng rng(43);
  const auto s = sample_uniform(gt, 500, rng);
  EXPECT_EQ(s.sizes(), gt.sizes());
  EXPECT_EQ(count(s), 500);
  expect_exact(s, gt);
  // More than the valid pixels: all of them.
  Rng rng2(1);
  const int64_t valid = count(gt);
  EXPECT_EQ(count(sample_uniform(gt, valid + 100, rng2)), valid);
  // Seeded: the same seed gives the same pattern, another seed another one.
  Rng a(7), b(7), c(8);
  EXPECT_TRUE(torch::equal(sample_uniform(gt, 50, a), sample_uniform(gt, 50, b)));
  EXPECT_FALSE(torch::equal(sample_uniform(gt, 50, a), sample_uniform(gt, 50, c)));
}

TEST(SparseSampling, UniformIsUniformOverValidPixels) {
  // Over many draws every valid pixel is picked about equally often.
  const auto gt = make_gt(10, 10);
  auto hits = torch::zeros({1, 10, 10});
  Rng rng(3);
  for (int i = 0; i < 2000; ++i) hits += (sample_uniform(gt, 10, rng) > 0).to(torch::kFloat32);
  const auto valid = gt > 0;
  const auto h = hits.masked_select(valid);
  // 100 valid pixels, 10 picks per draw: expected 200 hits each, std ~13.4.
  EXPECT_GT(h.min().item<float>(), 140.0f);
  EXPECT_LT(h.max().item<float>(), 260.0f);
  EXPECT_EQ(hits.masked_select(~valid).sum().item<float>(), 0.0f);
}

TEST(SparseSampling, GridPattern) {
  const auto gt = make_gt();
  GridPatternOptions g;
  g.rows = 6;
  g.cols = 8;
  g.fov_fraction = 1.0;
  Rng rng(0);
  const auto s = sample_grid(gt, g, rng);
  expect_exact(s, gt);
  // Rows at y = (r + 0.5) * 10 - 0.5, rounded: row 2 (y = 25) falls in the invalid band.
  int64_t expected = 0;
  for (int r = 0; r < 6; ++r) {
    const auto y = std::llround(-0.5 + (r + 0.5) * 10.0);
    if (!(y >= 20 && y < 30)) expected += 8;
  }
  EXPECT_EQ(count(s), expected);
  // Centre column positions: x = (c + 0.5) * 10 - 0.5 rounded.
  EXPECT_GT(s[0][std::llround(4.5)][std::llround(4.5)].item<float>(), 0.0f);
  g.jitter_px = 2.0;
  Rng j(1);
  const auto jittered = sample_grid(gt, g, j);
  expect_exact(jittered, gt);
  EXPECT_LE(count(jittered), 48);
  EXPECT_THROW(sample_grid(gt, GridPatternOptions{0, 3, 1.0, 0.0}, rng), DataError);
}

TEST(SparseSampling, SpotPattern) {
  const auto gt = make_gt();
  SpotPatternOptions o;
  o.spacing_px = 10.0;
  Rng rng(2);
  const auto centres = sample_spots(gt, o, rng);
  expect_exact(centres, gt);
  // Hexagonal lattice density: one spot per spacing^2 * sqrt(3)/2 pixels, minus the invalid band.
  const double expected = count(gt) / (10.0 * 10.0 * std::sqrt(3.0) / 2.0);
  EXPECT_NEAR(static_cast<double>(count(centres)), expected, 0.15 * expected);
  o.radius_px = 1.5;  // disks of 9 pixels (radius 1.5 covers the 3x3 block)
  Rng rng2(2);
  const auto disks = sample_spots(gt, o, rng2);
  expect_exact(disks, gt);
  EXPECT_GT(count(disks), 6 * count(centres));
  // A circular field of view removes the corners.
  o.radius_px = 0.0;
  o.fov_radius_fraction = 0.5;
  Rng rng3(2);
  const auto fov = sample_spots(gt, o, rng3);
  EXPECT_LT(count(fov), count(centres) / 2);
  EXPECT_EQ(fov[0][0][0].item<float>() + fov[0][59][79].item<float>(), 0.0f);
}

TEST(SparseSampling, StereoMissesTexturelessSpecularAndEdges) {
  const int64_t h = 40, w = 60;
  auto gt = torch::full({1, h, w}, 30.0f);
  gt.narrow(2, 40, 20).fill_(50.0f);  // a depth step at x = 40
  auto rgb = torch::full({3, h, w}, 0.5f);
  // Texture (checkerboard) on the left half only; a saturated highlight inside it.
  auto a = rgb.accessor<float, 3>();
  for (int64_t y = 0; y < h; ++y)
    for (int64_t x = 0; x < 30; ++x)
      for (int c = 0; c < 3; ++c) a[c][y][x] = ((x / 2 + y / 2) % 2) ? 0.3f : 0.6f;
  for (int64_t y = 10; y < 14; ++y)
    for (int64_t x = 10; x < 14; ++x)
      for (int c = 0; c < 3; ++c) a[c][y][x] = 1.0f;
  StereoPatternOptions o;
  o.density = 1.0;
  Rng rng(4);
  const auto s = sample_stereo(gt, rgb, o, rng);
  expect_exact(s, gt);
  // Textured, away from the highlight and the texture border: measured.
  EXPECT_GT(s[0][30][5].item<float>(), 0.0f);
  // Textureless right part: missing.
  EXPECT_EQ(s.narrow(2, 34, 26).sum().item<float>(), 0.0f);
  // The highlight and its matching window: missing.
  EXPECT_EQ(s[0][12][12].item<float>(), 0.0f);
  EXPECT_EQ(s[0][12][9].item<float>(), 0.0f);
  // Density keeps about that share.
  o.density = 0.5;
  Rng rng2(4);
  const auto half = sample_stereo(gt, rgb, o, rng2);
  expect_exact(half, gt);
  EXPECT_NEAR(static_cast<double>(count(half)), 0.5 * count(s), 0.1 * count(s));
}

TEST(SparseSampling, StereoMissesDepthDiscontinuities) {
  const int64_t h = 20, w = 40;
  auto gt = torch::full({1, h, w}, 30.0f);
  gt.narrow(2, 20, 20).fill_(50.0f);
  auto rgb = torch::zeros({3, h, w});
  auto a = rgb.accessor<float, 3>();
  for (int64_t y = 0; y < h; ++y)
    for (int64_t x = 0; x < w; ++x)
      for (int c = 0; c < 3; ++c) a[c][y][x] = ((x + y) % 2) ? 0.2f : 0.7f;
  StereoPatternOptions o;
  o.density = 1.0;
  Rng rng(0);
  const auto s = sample_stereo(gt, rgb, o, rng);
  expect_exact(s, gt);
  EXPECT_EQ(s[0][10][19].item<float>(), 0.0f);
  EXPECT_EQ(s[0][10][20].item<float>(), 0.0f);
  EXPECT_GT(s[0][10][17].item<float>(), 0.0f);
  EXPECT_GT(s[0][10][22].item<float>(), 0.0f);
}

TEST(SparseSampling, NoiseChangesOnlyMeasurements) {
  const auto gt = make_gt();
  Rng rng(9);
  const auto s = sample_uniform(gt, 400, rng);
  DepthNoiseOptions n;
  n.sigma_mm = 0.0;
  n.relative = 0.02;
  const auto noisy = add_depth_noise(s, n, rng);
  EXPECT_TRUE(torch::equal(noisy > 0, s > 0));
  const auto m = s > 0;
  const auto rel = (noisy.masked_select(m) - s.masked_select(m)) / s.masked_select(m);
  EXPECT_NEAR(rel.std().item<float>(), 0.02, 0.004);
  EXPECT_NEAR(rel.mean().item<float>(), 0.0, 0.004);
  n.outlier_fraction = 1.0;
  const auto outliers = add_depth_noise(s, n, rng);
  EXPECT_TRUE(torch::equal(outliers > 0, s > 0));
  EXPECT_TRUE(torch::all(outliers.masked_select(m) <= 2 * s.masked_select(m)).item<bool>());
}

TEST(SparseSampling, MaskOutFollowsTheReferenceRule) {
  const auto gt = make_gt();
  Rng rng(5);
  const auto s = sample_uniform(gt, 1000, rng);
  Rng never(1);
  EXPECT_TRUE(torch::equal(random_mask_out(s, 0.0, never), s));
  int64_t dropped_draws = 0;
  for (uint64_t seed = 0; seed < 40; ++seed) {
    Rng r(seed);
    const auto out = random_mask_out(s, 1.0, r);
    // Kept measurements are unchanged; nothing new appears.
    EXPECT_TRUE(torch::all((out == s) | (out == 0)).item<bool>());
    if (count(out) < count(s)) ++dropped_draws;
  }
  EXPECT_GT(dropped_draws, 35);
}

TEST(SparseSampling, SimulateCombinesPatternNoiseAndMaskOut) {
  DepthSample sample;
  sample.gt_depth_mm = make_gt();
  sample.rgb = torch::rand({3, 60, 80});
  SparseSamplerOptions o;
  o.uniform_count = 123;
  Rng a(1);
  const auto exact = simulate_sparse_depth(sample, o, a);
  EXPECT_EQ(count(exact), 123);
  expect_exact(exact, sample.gt_depth_mm);
  o.pattern = SparseSamplerOptions::Pattern::kGrid;
  Rng b(1);
  // Default 8 x 8 grid over the central 80 %: rows at y = 9, 15, 21, 27, ...; 21 and 27 fall
  // in the invalid band.
  EXPECT_EQ(count(simulate_sparse_depth(sample, o, b)), 48);
  o.pattern = SparseSamplerOptions::Pattern::kUniform;
  o.noise = DepthNoiseOptions{};
  Rng c(1);
  const auto noisy = simulate_sparse_depth(sample, o, c);
  EXPECT_EQ(count(noisy), 123);
  EXPECT_FALSE(torch::equal(noisy, exact));
}

}  // namespace
}  // namespace endoddc::data
