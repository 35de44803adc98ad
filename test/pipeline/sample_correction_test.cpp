#include "endoddc/pipeline/sample_correction.h"

#include <cmath>

#include <gtest/gtest.h>

#include "endoddc/data/baselines.h"
#include "endoddc/data/random.h"
#include "endoddc/data/sparse_sampling.h"
#include "endoddc/io/config_error.h"

namespace endoddc::pipeline {
namespace {

constexpr int64_t kHeight = 96, kWidth = 120;

// A curved wall, 30..70 mm, with a ridge: detail that nearest fill of sparse samples misses.
torch::Tensor surface_mm() {
  const auto y = torch::arange(kHeight, torch::kFloat).view({kHeight, 1}) / kHeight;
  const auto x = torch::arange(kWidth, torch::kFloat).view({1, kWidth}) / kWidth;
  return (30.0 + 30.0 * x * x + 10.0 * y + 4.0 * torch::sin(12.0 * x + 6.0 * y)).unsqueeze(0).contiguous();
}

torch::Tensor samples_of(const torch::Tensor& gt, int64_t count, uint64_t seed = 1) {
  data::Rng rng(seed);
  return data::sample_uniform(gt, count, rng);
}

double rmse(const torch::Tensor& a, const torch::Tensor& b) { return (a - b).pow(2).mean().sqrt().item<double>(); }

torch::Tensor all_valid() { return torch::ones({1, kHeight, kWidth}, torch::kBool); }

// The network's typical failure: right shape, wrong scale and offset.
torch::Tensor biased(const torch::Tensor& gt) { return 0.9 * gt + 3.0; }

TEST(SampleCorrection, ABiasedNetworkIsPulledToTheSamplesAtEveryDensity) {
  const auto gt = surface_mm();
  const auto network = biased(gt);
  for (const auto interpolation : {ResidualInterpolation::kGaussian, ResidualInterpolation::kLinear}) {
    SampleCorrectionOptions options;
    options.interpolation = interpolation;
    for (const int64_t count : {20, 200, 2000, 8000}) {
      const auto sparse = samples_of(gt, count);
      const auto corrected = correct_with_samples(network, all_valid(), sparse, options);
      const double before = rmse(network, gt), after = rmse(corrected.depth_mm, gt);
      const double nearest = rmse(data::nearest_fill(sparse), gt);
      EXPECT_LT(after, 0.25 * before) << to_string(interpolation) << ", " << count << " samples";
      // The network's shape survives where nearest fill has only the samples.
      EXPECT_LT(after, nearest) << to_string(interpolation) << ", " << count << " samples";
      EXPECT_TRUE(torch::equal(corrected.used, sparse > 0)) << "no outliers here";
    }
  }
}

TEST(SampleCorrection, LinearResidualsFollowTheSamplesCloserThanTheSmoothKernel) {
  // The network's error varies across the frame (a tilt): between samples the triangles carry the
  // residual's slope, the normalised convolution averages over neighbours at other residuals.
  const auto gt = surface_mm();
  const auto x = torch::arange(kWidth, torch::kFloat).view({1, 1, kWidth});
  const auto network = gt + 0.08 * x - 4.0;
  const auto sparse = samples_of(gt, 400);
  SampleCorrectionOptions gaussian, linear;
  gaussian.interpolation = ResidualInterpolation::kGaussian;
  linear.interpolation = ResidualInterpolation::kLinear;
  const double with_gaussian = rmse(correct_with_samples(network, all_valid(), sparse, gaussian).depth_mm, gt);
  const double with_linear = rmse(correct_with_samples(network, all_valid(), sparse, linear).depth_mm, gt);
  EXPECT_LT(with_linear, 0.8 * with_gaussian) << with_linear << " vs " << with_gaussian;
  EXPECT_EQ(parse_residual_interpolation("linear"), ResidualInterpolation::kLinear);
  EXPECT_THROW(parse_residual_interpolation("cubic"), io::ConfigError);
}

TEST(SampleCorrection, MeasuredPixelsReturnTheirMeasurement) {
  const auto gt = surface_mm();
  const auto sparse = samples_of(gt, 300);
  const auto has = sparse > 0;
  const auto corrected = correct_with_samples(biased(gt), all_valid(), sparse, {}).depth_mm;
  EXPECT_TRUE(torch::equal(corrected.masked_select(has), sparse.masked_select(has)));
  SampleCorrectionOptions smooth;
  smooth.keep_samples = false;
  const auto soft = correct_with_samples(biased(gt), all_valid(), sparse, smooth).depth_mm;
  EXPECT_FALSE(torch::equal(soft.masked_select(has), sparse.masked_select(has)));
  EXPECT_LT((soft - sparse).masked_select(has).abs().max().item<double>(), 2.0);
}

TEST(SampleCorrection, AnOutlierAmongAgreeingSamplesIsIgnored) {
  const auto gt = surface_mm();
  auto sparse = samples_of(gt, 3000);
  const auto has = (sparse[0] > 0).nonzero();
  const int64_t y = has[1500][0].item<int64_t>(), x = has[1500][1].item<int64_t>();
  sparse[0][y][x] = 2.0 * gt[0][y][x].item<float>();  // a multipath return, twice as far
  const auto corrected = correct_with_samples(biased(gt), all_valid(), sparse, {}).depth_mm;
  EXPECT_LT(std::abs(corrected[0][y][x].item<double>() - gt[0][y][x].item<double>()), 1.0);
  // Without the outlier test the wrong sample would be copied.
  SampleCorrectionOptions trusting;
  trusting.outlier_mm = 1e6;
  const auto copied = correct_with_samples(biased(gt), all_valid(), sparse, trusting).depth_mm;
  EXPECT_FLOAT_EQ(copied[0][y][x].item<float>(), sparse[0][y][x].item<float>());
}

TEST(SampleCorrection, InvalidPixelsAndFramesWithoutSamplesAreLeftAlone) {
  const auto gt = surface_mm();
  const auto network = biased(gt);
  auto valid = all_valid();
  valid.narrow(2, 0, 30).fill_(false);
  const auto corrected = correct_with_samples(network, valid, samples_of(gt, 500), {}).depth_mm;
  EXPECT_TRUE(torch::equal(corrected.narrow(2, 0, 30), network.narrow(2, 0, 30)));
  EXPECT_FALSE(torch::equal(corrected.narrow(2, 30, kWidth - 30), network.narrow(2, 30, kWidth - 30)));
  EXPECT_TRUE(torch::equal(correct_with_samples(network, all_valid(), torch::zeros_like(gt), {}).depth_mm, network));
}

TEST(SampleCorrection, ResidualInterpolationReproducesAConstantAndStaysInsideTheSamples) {
  const auto mask = samples_of(surface_mm(), 150) > 0;
  const auto constant = interpolate_residuals(torch::full({1, kHeight, kWidth}, 2.5), mask, 8.0, {});
  // float32 running sums along rows of 120: exact to well under a micrometre.
  EXPECT_NEAR(constant.min().item<double>(), 2.5, 1e-4);
  EXPECT_NEAR(constant.max().item<double>(), 2.5, 1e-4);
  const auto values = torch::rand({1, kHeight, kWidth}) * 4.0 - 2.0;
  const auto mixed = interpolate_residuals(values, mask, 8.0, {});
  EXPECT_GE(mixed.min().item<double>(), values.masked_select(mask).min().item<double>() - 1e-4);
  EXPECT_LE(mixed.max().item<double>(), values.masked_select(mask).max().item<double>() + 1e-4);
}

TEST(SampleCorrection, BadOptionsAreConfigErrors) {
  SampleCorrectionOptions o;
  o.scales = 0;
  EXPECT_THROW(o.validate(), io::ConfigError);
  o = {};
  o.spacing_factor = -1.0;
  EXPECT_THROW(o.validate(), io::ConfigError);
  o = {};
  o.coarse_weight = 0.0;
  EXPECT_THROW(o.validate(), io::ConfigError);
  EXPECT_NO_THROW(SampleCorrectionOptions{}.validate());
}

}  // namespace
}  // namespace endoddc::pipeline
