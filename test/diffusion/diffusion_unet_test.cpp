#include "endoddc/diffusion/diffusion_unet.h"

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>
#include <string>

#include "support/golden.h"

namespace endoddc::diffusion {
namespace {

diffusion::UnetOptions small_options() {
  diffusion::UnetOptions o;
  o.channels = 16;
  o.groups = 8;
  o.channel_mult = {1, 2};
  o.num_res_blocks = 1;
  o.attention_level = 1;
  return o;
}

bool has_parameter(torch::nn::Module& m, const std::string& name) {
  return m.named_parameters().find(name) != nullptr;
}

TEST(DiffusionUnet, MatchesTheReferenceGolden) {
  torch::NoGradGuard no_grad;
  const auto golden = endoddc::test::load_golden("unet.safetensors");
  DiffusionUnet unet(diffusion::UnetOptions{});
  endoddc::test::golden_fill(*unet, "lrdm.Unet");
  unet->eval();
  const auto eps = unet->forward(golden.at("in.x"), golden.at("in.t"));
  endoddc::test::expect_golden_close(eps, golden.at("out.eps"), endoddc::test::kGoldenTolerance, "eps");
}

TEST(DiffusionUnet, KeepsShapeAndDtype) {
  torch::NoGradGuard no_grad;
  DiffusionUnet unet(small_options());
  EXPECT_EQ(unet->size_multiple(), 2);
  const auto x = torch::randn({3, 2, 6, 10}, torch::kFloat64);
  unet->to(torch::kFloat64);
  const auto eps = unet->forward(x, torch::tensor({0.0, 500.0, 999.0}, torch::kFloat64));
  EXPECT_EQ(eps.sizes(), torch::IntArrayRef({3, 1, 6, 10}));
  EXPECT_EQ(eps.scalar_type(), torch::kFloat64);
  EXPECT_TRUE(torch::isfinite(eps).all().item<bool>());
}

TEST(DiffusionUnet, TimestepChangesThePrediction) {
  torch::NoGradGuard no_grad;
  DiffusionUnet unet(small_options());
  const auto x = torch::randn({1, 2, 4, 4}).repeat({2, 1, 1, 1});
  const auto eps = unet->forward(x, torch::tensor({10.0f, 900.0f}));
  EXPECT_FALSE(torch::allclose(eps[0], eps[1]));
}

TEST(DiffusionUnet, AttentionSitsAtTheConfiguredLevelAndInTheMiddle) {
  DiffusionUnet with_attn(small_options());
  EXPECT_TRUE(has_parameter(*with_attn, "down.1.attn.0.q.weight"));
  EXPECT_TRUE(has_parameter(*with_attn, "up.1.attn.1.proj_out.bias"));
  EXPECT_FALSE(has_parameter(*with_attn, "down.0.attn.0.q.weight"));
  EXPECT_TRUE(has_parameter(*with_attn, "mid.attn_1.k.weight"));
  EXPECT_TRUE(has_parameter(*with_attn, "down.0.downsample.conv.weight"));
  EXPECT_FALSE(has_parameter(*with_attn, "down.1.downsample.conv.weight"));
  EXPECT_TRUE(has_parameter(*with_attn, "up.1.upsample.conv.weight"));
  EXPECT_FALSE(has_parameter(*with_attn, "up.0.upsample.conv.weight"));
  // Each up level has num_res_blocks + 1 blocks.
  EXPECT_TRUE(has_parameter(*with_attn, "up.0.block.1.nin_shortcut.weight"));
  EXPECT_FALSE(has_parameter(*with_attn, "up.0.block.2.conv1.weight"));
  auto o = small_options();
  o.attention_level = 2;  // beyond the last level: only the mid block attends
  DiffusionUnet no_level_attn(o);
  for (const auto& p : no_level_attn->named_parameters()) {
    EXPECT_EQ(p.key().find(".attn."), std::string::npos) << p.key();
  }
  EXPECT_TRUE(has_parameter(*no_level_attn, "mid.attn_1.q.weight"));
}

TEST(DiffusionUnet, RejectsSizesOffTheMultiple) {
  DiffusionUnet unet(diffusion::UnetOptions{});
  EXPECT_EQ(unet->size_multiple(), 8);
  try {
    unet->forward(torch::zeros({1, 2, 16, 20}), torch::zeros({1}));
    FAIL() << "expected a size error";
  } catch (const c10::Error& e) {
    EXPECT_NE(std::string(e.what()).find("multiples of 8"), std::string::npos) << e.what();
  }
  EXPECT_THROW(unet->forward(torch::zeros({1, 3, 16, 16}), torch::zeros({1})), c10::Error);
  EXPECT_THROW(unet->forward(torch::zeros({2, 2, 16, 16}), torch::zeros({1})), c10::Error);
}

TEST(DiffusionUnet, RejectsBadOptions) {
  auto o = small_options();
  o.groups = 5;
  EXPECT_THROW(DiffusionUnet{o}, std::invalid_argument);
  o = small_options();
  o.channel_mult.clear();
  EXPECT_THROW(DiffusionUnet{o}, std::invalid_argument);
  o = small_options();
  o.num_res_blocks = 0;
  EXPECT_THROW(DiffusionUnet{o}, std::invalid_argument);
}

TEST(TimestepEmbedding, IsSinThenCosOfGeometricFrequencies) {
  const auto t = torch::tensor({0.0, 3.0}, torch::kFloat64);
  const auto e = timestep_embedding(t, 8);  // half 4: f_k = 10000^(-k/3)
  ASSERT_EQ(e.sizes(), torch::IntArrayRef({2, 8}));
  for (int64_t k = 0; k < 4; ++k) {
    const double f = std::pow(10000.0, -static_cast<double>(k) / 3.0);
    EXPECT_NEAR(e[0][k].item<double>(), 0.0, 1e-12);
    EXPECT_NEAR(e[0][4 + k].item<double>(), 1.0, 1e-12);
    EXPECT_NEAR(e[1][k].item<double>(), std::sin(3.0 * f), 1e-12);
    EXPECT_NEAR(e[1][4 + k].item<double>(), std::cos(3.0 * f), 1e-12);
  }
  EXPECT_EQ(timestep_embedding(t, 9).size(1), 9);
  EXPECT_EQ(timestep_embedding(t, 9)[1][8].item<double>(), 0.0);
}

TEST(TimestepEmbedding, ReducedPrecisionTimestepsAreEmbeddedInFloat32) {
  // 950 is exact in float32; bf16 rounds it to 952, so the embedding must not compute in bf16.
  const auto t32 = torch::tensor({950.0f, 1.0f});
  const auto e32 = timestep_embedding(t32, 16);
  EXPECT_EQ(e32.scalar_type(), torch::kFloat);
  const auto t_half = torch::tensor({950.0, 1.0}, torch::kHalf);  // fp16 holds 950 exactly
  EXPECT_TRUE(torch::equal(timestep_embedding(t_half, 16), e32));
  EXPECT_EQ(torch::tensor({950.0f}).to(torch::kBFloat16).item<float>(), 952.0f);  // why it matters
}

}  // namespace
}  // namespace endoddc::diffusion
