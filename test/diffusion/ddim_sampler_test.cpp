#include "endoddc/diffusion/ddim_sampler.h"

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>
#include <vector>

#include "endoddc/diffusion/diffusion_unet.h"
#include "endoddc/diffusion/seeded_noise.h"
#include "support/golden.h"

namespace endoddc::diffusion {
namespace {

DdimSampler reference_sampler(double eta = 0.0) { return DdimSampler(NoiseSchedule(1000, 1e-4, 2e-2), 20, eta); }

TEST(DdimSampler, MatchesTheReferenceGolden) {
  torch::NoGradGuard no_grad;
  const auto golden = endoddc::test::load_golden("ddim.safetensors");
  DiffusionUnet unet(diffusion::UnetOptions{});
  endoddc::test::golden_fill(*unet, "lrdm.Unet");
  unet->eval();
  const auto sampler = reference_sampler();
  const auto x0 = sampler.sample([&](const torch::Tensor& x, const torch::Tensor& t) { return unet->forward(x, t); },
                                 golden.at("in.condition"), golden.at("in.x_T"));
  endoddc::test::expect_golden_close(x0, golden.at("out.x_0"), endoddc::test::kGoldenTolerance, "x_0");
}

TEST(DdimSampler, ZeroNoisePredictionRescalesByTheFirstAlphaBar) {
  // eps = 0: each step multiplies x by sqrt(a_t' / a_t); the product telescopes to 1 / sqrt(a_950).
  const auto sampler = reference_sampler();
  torch::manual_seed(5);
  const auto x_T = torch::randn({2, 1, 4, 6}, torch::kFloat64);
  const auto condition = torch::randn({2, 1, 4, 6}, torch::kFloat64);
  const auto x0 = sampler.sample([](const torch::Tensor& x, const torch::Tensor&) {
    return torch::zeros_like(x.slice(1, 1, 2));
  }, condition, x_T);
  const double expected_scale = 1.0 / std::sqrt(static_cast<double>(sampler.schedule().alpha_bar(950)));
  EXPECT_TRUE(torch::allclose(x0, x_T * expected_scale, 1e-5, 0.0));
}

TEST(DdimSampler, PassesConditionFirstAndVisitsTheTimestepsInOrder) {
  const auto sampler = reference_sampler();
  const auto condition = torch::full({1, 1, 2, 2}, 3.0);
  const auto x_T = torch::full({1, 1, 2, 2}, -2.0);
  std::vector<double> seen;
  sampler.sample([&](const torch::Tensor& input, const torch::Tensor& t) {
    EXPECT_EQ(input.size(1), 2);
    EXPECT_TRUE(torch::equal(input.select(1, 0), condition.select(1, 0)));
    EXPECT_EQ(t.sizes(), torch::IntArrayRef({1}));
    EXPECT_EQ(t.scalar_type(), torch::kFloat32);
    seen.push_back(t.item<double>());
    return torch::zeros_like(x_T);
  }, condition, x_T);
  std::vector<double> expected;
  for (int t = 950; t >= 0; t -= 50) expected.push_back(t);
  EXPECT_EQ(seen, expected);
}

// Predicts exactly the noise that separates x_t from a known x0: DDIM must then return x0 for any eta.
NoisePredictor oracle(const NoiseSchedule& schedule, const torch::Tensor& x0_true) {
  return [&schedule, x0_true](const torch::Tensor& input, const torch::Tensor& t) {
    const auto x_t = input.slice(1, 1, 2);
    const double a = schedule.alpha_bar(static_cast<int64_t>(t[0].item<double>()));
    return (x_t - std::sqrt(a) * x0_true) / std::sqrt(1.0 - a);
  };
}

TEST(DdimSampler, OraclePredictorRecoversX0Deterministically) {
  const auto sampler = reference_sampler();
  torch::manual_seed(6);
  const auto x0_true = torch::rand({2, 1, 3, 5}, torch::kFloat64) * 2 - 1;
  const auto noise = torch::randn({2, 1, 3, 5}, torch::kFloat64);
  const double a1 = sampler.schedule().alpha_bar(950);
  const auto x_T = std::sqrt(a1) * x0_true + std::sqrt(1.0 - a1) * noise;
  const auto x0 = sampler.sample(oracle(sampler.schedule(), x0_true), torch::zeros_like(x_T), x_T);
  EXPECT_TRUE(torch::allclose(x0, x0_true, 1e-5, 1e-5));
}

TEST(DdimSampler, OraclePredictorRecoversX0WithEta) {
  const auto sampler = reference_sampler(/*eta=*/0.7);
  torch::manual_seed(7);
  const auto x0_true = torch::rand({1, 1, 3, 5}, torch::kFloat64) * 2 - 1;
  const auto x_T = torch::randn({1, 1, 3, 5}, torch::kFloat64);
  auto generator = make_cpu_generator(11);
  const auto x0 = sampler.sample(oracle(sampler.schedule(), x0_true), torch::zeros_like(x_T), x_T, &generator);
  EXPECT_TRUE(torch::allclose(x0, x0_true, 1e-5, 1e-5));
}

TEST(DdimSampler, EtaNoiseIsSeeded) {
  const auto sampler = reference_sampler(/*eta=*/1.0);
  const auto x_T = torch::ones({1, 1, 2, 3});
  const auto zero = [](const torch::Tensor& input, const torch::Tensor&) {
    return torch::zeros_like(input.slice(1, 1, 2));
  };
  auto g1 = make_cpu_generator(1);
  auto g1_again = make_cpu_generator(1);
  auto g2 = make_cpu_generator(2);
  const auto a = sampler.sample(zero, x_T, x_T, &g1);
  const auto b = sampler.sample(zero, x_T, x_T, &g1_again);
  const auto c = sampler.sample(zero, x_T, x_T, &g2);
  EXPECT_TRUE(torch::equal(a, b));
  EXPECT_FALSE(torch::equal(a, c));
  EXPECT_THROW(sampler.sample(zero, x_T, x_T, nullptr), c10::Error);
  // eta = 0 never touches the generator.
  auto untouched = make_cpu_generator(1);
  reference_sampler().sample(zero, x_T, x_T, &untouched);
  auto fresh = make_cpu_generator(1);
  EXPECT_TRUE(torch::equal(torch::randn({4}, untouched), torch::randn({4}, fresh)));
}

TEST(DdimSampler, IsDifferentiableThroughEveryStep) {
  const auto sampler = DdimSampler(NoiseSchedule(1000, 1e-4, 2e-2), 5, 0.0);
  const auto weight = torch::tensor({0.3}, torch::kFloat64).requires_grad_(true);
  const auto x_T = torch::randn({1, 1, 2, 2}, torch::kFloat64);
  const auto x0 = sampler.sample([&](const torch::Tensor& input, const torch::Tensor&) {
    return weight * input.slice(1, 1, 2) + input.slice(1, 0, 1);
  }, torch::ones_like(x_T), x_T);
  x0.sum().backward();
  ASSERT_TRUE(weight.grad().defined());
  EXPECT_TRUE(std::isfinite(weight.grad().item<double>()));
  EXPECT_NE(weight.grad().item<double>(), 0.0);
}

TEST(DdimSampler, RejectsBadInput) {
  EXPECT_THROW(DdimSampler(NoiseSchedule(1000, 1e-4, 2e-2), 20, -0.1), std::invalid_argument);
  EXPECT_THROW(DdimSampler(NoiseSchedule(1000, 1e-4, 2e-2), 0, 0.0), std::invalid_argument);
  const auto sampler = reference_sampler();
  const auto zero = [](const torch::Tensor& input, const torch::Tensor&) {
    return torch::zeros_like(input.slice(1, 1, 2));
  };
  EXPECT_THROW(sampler.sample(zero, torch::zeros({1, 1, 2, 2}), torch::zeros({1, 1, 2, 3})), c10::Error);
  EXPECT_THROW(sampler.sample(zero, torch::zeros({1, 2, 2}), torch::zeros({1, 2, 2})), c10::Error);
}

}  // namespace
}  // namespace endoddc::diffusion
