#include "endoddc/diffusion/noise_schedule.h"

#include <gtest/gtest.h>

#include <stdexcept>
#include <vector>

#include "support/golden.h"

namespace endoddc::diffusion {
namespace {

NoiseSchedule reference_schedule() { return NoiseSchedule(1000, 1e-4, 2e-2); }

TEST(NoiseSchedule, AlphaBarMatchesTheReferenceValues) {
  const auto s = reference_schedule();
  // NETWORK.md §6.3, to the printed digits.
  EXPECT_NEAR(s.alpha_bar(0), 0.9999, 5e-8);
  EXPECT_NEAR(s.alpha_bar(50), 0.96995, 5e-6);
  EXPECT_NEAR(s.alpha_bar(500), 0.07780, 5e-6);
  EXPECT_NEAR(s.alpha_bar(950), 1.0604e-4, 5e-9);
  EXPECT_NEAR(s.alpha_bar(999), 4.036e-5, 5e-9);
  EXPECT_EQ(s.alpha_bar(-1), 1.0f);
  EXPECT_THROW(s.alpha_bar(-2), std::out_of_range);
  EXPECT_THROW(s.alpha_bar(1000), std::out_of_range);
}

TEST(NoiseSchedule, BetasEqualTheReferenceBitForBit) {
  const auto golden = endoddc::test::load_golden("ddim.safetensors");
  const auto s = reference_schedule();
  ASSERT_EQ(s.betas().sizes(), golden.at("out.betas").sizes());
  EXPECT_TRUE(torch::equal(s.betas(), golden.at("out.betas")));
  EXPECT_EQ(s.betas()[0].item<float>(), 1e-4f);
  EXPECT_EQ(s.betas()[999].item<float>(), 2e-2f);
}

TEST(NoiseSchedule, AlphasCumprodEqualsTheReferenceCumprodOnTheCpu) {
  // The reference evaluates (1 - beta).cumprod(0) on a float32 CPU tensor.
  const auto s = reference_schedule();
  const auto expected = torch::cumprod(1 - s.betas(), 0);
  EXPECT_TRUE(torch::equal(s.alphas_cumprod(), expected));
  EXPECT_EQ(s.alphas_cumprod().scalar_type(), torch::kFloat32);
}

TEST(NoiseSchedule, TensorLookupFollowsTheTable) {
  const auto s = reference_schedule();
  const auto t = torch::tensor({0, 500, 999, 50}, torch::kLong).reshape({2, 2});
  const auto a = s.alpha_bar(t, torch::TensorOptions().dtype(torch::kFloat64));
  ASSERT_EQ(a.sizes(), t.sizes());
  EXPECT_EQ(a.scalar_type(), torch::kFloat64);
  EXPECT_EQ(a[0][1].item<double>(), static_cast<double>(s.alpha_bar(500)));
  EXPECT_EQ(a[1][1].item<double>(), static_cast<double>(s.alpha_bar(50)));
  EXPECT_THROW(s.alpha_bar(torch::tensor({1000}, torch::kLong), torch::TensorOptions()), c10::Error);
  EXPECT_THROW(s.alpha_bar(torch::tensor({1.0f}), torch::TensorOptions()), c10::Error);
}

TEST(NoiseSchedule, RejectsBadOptions) {
  EXPECT_THROW(NoiseSchedule(1, 1e-4, 2e-2), std::invalid_argument);
  EXPECT_THROW(NoiseSchedule(1000, 2e-2, 1e-4), std::invalid_argument);
  EXPECT_THROW(NoiseSchedule(1000, 0.0, 2e-2), std::invalid_argument);
  EXPECT_THROW(NoiseSchedule(1000, 1e-4, 1.0), std::invalid_argument);
}

TEST(DdimTimesteps, VisitsEverySkipthStepFromTheTop) {
  std::vector<int64_t> expected;
  for (int64_t t = 950; t >= 0; t -= 50) expected.push_back(t);
  EXPECT_EQ(ddim_timesteps(1000, 20), expected);
  EXPECT_EQ(ddim_timesteps(1000, 1), (std::vector<int64_t>{0}));
  EXPECT_EQ(ddim_timesteps(10, 3), (std::vector<int64_t>{9, 6, 3, 0}));  // skip 3, as range(0, 10, 3)
  EXPECT_EQ(ddim_timesteps(4, 4), (std::vector<int64_t>{3, 2, 1, 0}));
  EXPECT_THROW(ddim_timesteps(1000, 0), std::invalid_argument);
  EXPECT_THROW(ddim_timesteps(10, 11), std::invalid_argument);
}

}  // namespace
TEST(DdimTimesteps, TrailingSpacingStartsAtTheTopOfTheRange) {
  std::vector<int64_t> expected;
  for (int64_t t = 999; t >= 0; t -= 50) expected.push_back(t);
  EXPECT_EQ(ddim_timesteps(1000, 20, TimestepSpacing::kTrailing), expected);
  EXPECT_EQ(ddim_timesteps(1000, 1, TimestepSpacing::kTrailing), (std::vector<int64_t>{999}));
  EXPECT_EQ(ddim_timesteps(1000, 2, TimestepSpacing::kTrailing), (std::vector<int64_t>{999, 499}));
  // Any step count, exactly that many steps (rounded strides): 1000 / 3 = 333.3.
  EXPECT_EQ(ddim_timesteps(1000, 3, TimestepSpacing::kTrailing), (std::vector<int64_t>{999, 666, 332}));
  EXPECT_EQ(ddim_timesteps(10, 3, TimestepSpacing::kLeading), ddim_timesteps(10, 3));
  EXPECT_THROW(ddim_timesteps(10, 11, TimestepSpacing::kTrailing), std::invalid_argument);
}

TEST(DdimTimesteps, AStartStepBoundsTheSampledRange) {
  DiffusionOptions o;
  EXPECT_EQ(ddim_timesteps(o), ddim_timesteps(1000, 20));  // the reference's default
  o.start_step = 499;
  o.sampling_steps = 5;
  o.timestep_spacing = TimestepSpacing::kTrailing;
  EXPECT_EQ(ddim_timesteps(o), (std::vector<int64_t>{499, 399, 299, 199, 99}));
  o.timestep_spacing = TimestepSpacing::kLeading;
  EXPECT_EQ(ddim_timesteps(o), (std::vector<int64_t>{400, 300, 200, 100, 0}));
}

TEST(DiffusionOptions, ValidatesTheSchedule) {
  DiffusionOptions o;
  o.sampling_steps = 3;  // 1000 is no multiple of 3: leading would visit 4 steps
  EXPECT_THROW(o.validate(), std::invalid_argument);
  o.timestep_spacing = TimestepSpacing::kTrailing;
  EXPECT_NO_THROW(o.validate());
  o.start_step = 1000;
  EXPECT_THROW(o.validate(), std::invalid_argument);
  o.start_step = 2;  // range 3 >= 3 steps
  EXPECT_NO_THROW(o.validate());
  o.start_step = 1;  // range 2 < 3 steps
  EXPECT_THROW(o.validate(), std::invalid_argument);
  o.start_step = 500;
  o.init = DiffusionInit::kNoise;  // pure noise at t = 500 is not a state the sampler can be in
  EXPECT_THROW(o.validate(), std::invalid_argument);
  EXPECT_EQ(parse_timestep_spacing("trailing"), TimestepSpacing::kTrailing);
  EXPECT_THROW(parse_timestep_spacing("linspace"), std::invalid_argument);
}


}  // namespace endoddc::diffusion
