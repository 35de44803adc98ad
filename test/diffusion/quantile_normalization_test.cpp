#include "endoddc/diffusion/quantile_normalization.h"

#include <gtest/gtest.h>

#include "support/golden.h"

namespace endoddc::diffusion {
namespace {

using diffusion::QuantileScope;

TEST(QuantileNormalization, MatchesTheReferenceGolden) {
  const auto golden = endoddc::test::load_golden("quantile_norm.safetensors");
  const auto& x = golden.at("in.x");  // [1, 1, 16, 24]
  for (auto scope : {diffusion::QuantileScope::kBatch, diffusion::QuantileScope::kSample}) {
    const auto range = quantile_range(x, 0.02, 0.98, scope);
    ASSERT_EQ(range.low.sizes(), torch::IntArrayRef({1}));
    endoddc::test::expect_golden_close(range.low, golden.at("out.q02"), endoddc::test::kGoldenTolerance, "q02");
    endoddc::test::expect_golden_close(range.high, golden.at("out.q98"), endoddc::test::kGoldenTolerance, "q98");
    const auto normalized = normalize(x, range);
    endoddc::test::expect_golden_close(normalized, golden.at("out.normalized"), endoddc::test::kGoldenTolerance,
                                       "normalized");
    endoddc::test::expect_golden_close(denormalize(normalized, range), golden.at("out.inverse"),
                                       endoddc::test::kGoldenTolerance, "inverse");
  }
}

TEST(QuantileNormalization, LinearInterpolationOnAKnownRamp) {
  // 0, 1, ..., 100: the 2 % and 98 % quantiles are 2 and 98; 0.3 of a step for the 0.303 level.
  const auto ramp = torch::arange(101, torch::kFloat32).reshape({1, 1, 1, 101});
  const auto range = quantile_range(ramp, 0.02, 0.98, diffusion::QuantileScope::kSample);
  EXPECT_NEAR(range.low.item<float>(), 2.0f, 1e-5);
  EXPECT_NEAR(range.high.item<float>(), 98.0f, 1e-5);
  const auto other = quantile_range(ramp, 0.303, 0.5, diffusion::QuantileScope::kSample);
  EXPECT_NEAR(other.low.item<float>(), 30.3f, 1e-4);
  const auto y = normalize(ramp, range);
  EXPECT_NEAR(y[0][0][0][2].item<float>(), -1.0f, 1e-6);
  EXPECT_NEAR(y[0][0][0][98].item<float>(), 1.0f, 1e-6);
  EXPECT_NEAR(y[0][0][0][50].item<float>(), 0.0f, 1e-6);
  EXPECT_NEAR(y[0][0][0][0].item<float>(), -1.0f - 2.0f / 48.0f, 1e-6);  // no clipping
}

TEST(QuantileNormalization, SampleScopeIsPerSampleAndBatchScopeIsGlobal) {
  torch::manual_seed(3);
  auto x = torch::rand({2, 1, 8, 12});
  x[1] = x[1] * 50 + 20;  // a second sample on another scale
  const auto per_sample = quantile_range(x, 0.02, 0.98, diffusion::QuantileScope::kSample);
  ASSERT_EQ(per_sample.low.sizes(), torch::IntArrayRef({2}));
  for (int64_t b = 0; b < 2; ++b) {
    const auto alone = quantile_range(x.slice(0, b, b + 1), 0.02, 0.98, diffusion::QuantileScope::kBatch);
    EXPECT_EQ(per_sample.low[b].item<float>(), alone.low.item<float>());
    EXPECT_EQ(per_sample.high[b].item<float>(), alone.high.item<float>());
    const auto y = normalize(x, per_sample).slice(0, b, b + 1);
    EXPECT_TRUE(torch::allclose(y, normalize(x.slice(0, b, b + 1), alone)));
  }
  const auto batch = quantile_range(x, 0.02, 0.98, diffusion::QuantileScope::kBatch);
  ASSERT_EQ(batch.low.sizes(), torch::IntArrayRef({1}));
  EXPECT_NEAR(batch.low.item<float>(), torch::quantile(x.flatten(), 0.02).item<float>(), 1e-6);
  EXPECT_GT(batch.high.item<float>(), per_sample.high[0].item<float>());
  EXPECT_TRUE(torch::allclose(denormalize(normalize(x, per_sample), per_sample), x, 1e-5, 1e-5));
  EXPECT_TRUE(torch::allclose(denormalize(normalize(x, batch), batch), x, 1e-5, 1e-5));
}

TEST(QuantileNormalization, ConstantMapStaysFinite) {
  const auto x = torch::full({2, 1, 4, 4}, 7.5);
  const auto range = quantile_range(x, 0.02, 0.98, diffusion::QuantileScope::kSample);
  const auto y = normalize(x, range);
  EXPECT_TRUE(torch::isfinite(y).all().item<bool>());
  EXPECT_TRUE(torch::equal(y, torch::full_like(y, -1.0)));
  EXPECT_TRUE(torch::equal(denormalize(torch::randn_like(x), range), x));
  EXPECT_GT(kMinQuantileSpan, 0.0);
}

TEST(QuantileNormalization, KeepsDtypeAndIsDifferentiable) {
  torch::manual_seed(4);
  const auto x = torch::rand({2, 1, 5, 7}, torch::kFloat64).requires_grad_(true);
  const auto range = quantile_range(x, 0.02, 0.98, diffusion::QuantileScope::kSample);
  const auto y = normalize(x * 3, range);
  EXPECT_EQ(y.scalar_type(), torch::kFloat64);
  (y.square().sum() + range.high.sum()).backward();
  ASSERT_TRUE(x.grad().defined());
  EXPECT_TRUE(torch::isfinite(x.grad()).all().item<bool>());
  EXPECT_GT(x.grad().abs().sum().item<double>(), 0.0);
}

TEST(QuantileNormalization, ReducedPrecisionMapsKeepTheirDtype) {
  const auto ramp = torch::arange(101, torch::kFloat32).reshape({1, 1, 1, 101});
  const auto range = quantile_range(ramp.to(torch::kBFloat16), 0.02, 0.98, diffusion::QuantileScope::kSample);
  EXPECT_EQ(range.low.scalar_type(), torch::kBFloat16);
  EXPECT_NEAR(range.low.item<float>(), 2.0f, 1e-2);
  EXPECT_NEAR(range.high.item<float>(), 98.0f, 0.5);
}

TEST(QuantileNormalization, RejectsBadInput) {
  EXPECT_THROW(quantile_range(torch::zeros({0}), 0.02, 0.98, diffusion::QuantileScope::kBatch), c10::Error);
  EXPECT_THROW(quantile_range(torch::zeros({2, 3}, torch::kLong), 0.02, 0.98, diffusion::QuantileScope::kBatch), c10::Error);
  EXPECT_THROW(quantile_range(torch::zeros({2, 3}), 0.98, 0.02, diffusion::QuantileScope::kBatch), c10::Error);
  const auto range = quantile_range(torch::rand({3, 1, 2, 2}), 0.02, 0.98, diffusion::QuantileScope::kSample);
  EXPECT_THROW(normalize(torch::rand({2, 1, 2, 2}), range), c10::Error);
}

}  // namespace
}  // namespace endoddc::diffusion
