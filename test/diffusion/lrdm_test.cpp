#include "endoddc/diffusion/lrdm.h"

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "endoddc/diffusion/seeded_noise.h"
#include "support/shared_paths.h"

namespace endoddc::diffusion {
namespace {

using diffusion::DiffusionCondition;
using diffusion::DiffusionGrid;
using diffusion::DiffusionInit;
using diffusion::TimestepSpacing;

struct TsvRow {
  std::string name;
  std::vector<int64_t> shape;
};

std::vector<TsvRow> reference_rows(const std::string& prefix) {
  std::ifstream in(endoddc::test::shared_dir() + "/reference/endoddc_state_dict.tsv");
  EXPECT_TRUE(in.good());
  std::vector<TsvRow> rows;
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind(prefix, 0) != 0) continue;
    std::istringstream fields(line);
    std::string name, shape;
    std::getline(fields, name, '\t');
    std::getline(fields, shape, '\t');
    TsvRow row{name.substr(prefix.size()), {}};
    for (char& c : shape) {
      if (c == '[' || c == ']' || c == ',') c = ' ';
    }
    std::istringstream dims(shape);
    for (int64_t d; dims >> d;) row.shape.push_back(d);
    rows.push_back(row);
  }
  return rows;
}

diffusion::DiffusionOptions small_options() {
  diffusion::DiffusionOptions o;
  o.unet.channels = 16;
  o.unet.groups = 8;
  o.unet.channel_mult = {1, 2, 2};
  o.unet.num_res_blocks = 1;
  o.unet.attention_level = 2;  // the coarsest level: cheap attention
  o.sampling_steps = 4;
  return o;
}

constexpr int64_t kHidden = 8;

struct Inputs {
  torch::Tensor init_depth;  // [B, 1, h, w] mm
  torch::Tensor hidden;      // [B, kHidden, h, w]
};

Inputs make_inputs(int64_t batch, int64_t h, int64_t w, uint64_t seed = 0) {
  torch::manual_seed(seed);
  return {torch::rand({batch, 1, h, w}) * 60 + 20, torch::randn({batch, kHidden, h, w})};
}

// Zero conv_out: the UNet then predicts eps = 0 exactly.
void zero_unet_output(Lrdm& lrdm) {
  torch::NoGradGuard no_grad;
  for (auto& p : lrdm->named_parameters()) {
    if (p.key().rfind("Unet.conv_out.", 0) == 0) p.value().zero_();
  }
}

TEST(Lrdm, PaperParametersEqualTheReferenceStateDict) {
  Lrdm lrdm(diffusion::DiffusionOptions{}, 64);
  const auto rows = reference_rows("lrdm.");
  ASSERT_EQ(rows.size(), 332u);
  const auto params = lrdm->named_parameters();
  ASSERT_EQ(params.size(), rows.size());
  for (size_t i = 0; i < rows.size(); ++i) {
    const auto& item = params[i];
    EXPECT_EQ(item.key(), rows[i].name) << "position " << i;
    EXPECT_EQ(item.value().sizes(), torch::IntArrayRef(rows[i].shape)) << rows[i].name;
  }
  EXPECT_EQ(lrdm->named_buffers().size(), 0u);
  EXPECT_EQ(lrdm->unet_grid(57, 76).height(), 64);
  EXPECT_EQ(lrdm->unet_grid(57, 76).width(), 80);
}

TEST(Lrdm, SameSeedSameSampleOtherSeedOtherSample) {
  torch::NoGradGuard no_grad;
  for (auto init : {diffusion::DiffusionInit::kNoise, diffusion::DiffusionInit::kCoarseDepth}) {
    auto o = small_options();
    o.init = init;
    Lrdm lrdm(o, kHidden);
    const auto in = make_inputs(2, 12, 16);
    const auto a = lrdm->sample(in.init_depth, in.hidden, c10::nullopt, 43);
    const auto b = lrdm->sample(in.init_depth, in.hidden, c10::nullopt, 43);
    const auto c = lrdm->sample(in.init_depth, in.hidden, c10::nullopt, 44);
    EXPECT_TRUE(torch::equal(a, b)) << static_cast<int>(init);
    EXPECT_FALSE(torch::equal(a, c)) << static_cast<int>(init);
    EXPECT_TRUE(torch::isfinite(a).all().item<bool>());
  }
}

TEST(Lrdm, NativeGridCropsBackToTheInputSize) {
  torch::NoGradGuard no_grad;
  auto o = small_options();
  o.grid = diffusion::DiffusionGrid::kNative;
  Lrdm lrdm(o, kHidden);
  EXPECT_EQ(lrdm->unet_grid(57, 76).height(), 60);
  EXPECT_EQ(lrdm->unet_grid(57, 76).width(), 76);
  const auto in = make_inputs(1, 57, 76);
  const auto depth = lrdm->sample(in.init_depth, in.hidden, c10::nullopt, 1);
  EXPECT_EQ(depth.sizes(), torch::IntArrayRef({1, 1, 57, 76}));
  EXPECT_EQ(depth.scalar_type(), torch::kFloat32);
  // Initial noise on the native grid is replicate-padded like the condition.
  const auto native_noise = torch::randn({1, 1, 57, 76});
  const auto padded_noise = lrdm->unet_grid(57, 76).to_grid(native_noise);
  EXPECT_TRUE(torch::equal(lrdm->sample(in.init_depth, in.hidden, native_noise, 1),
                           lrdm->sample(in.init_depth, in.hidden, padded_noise, 1)));
  EXPECT_THROW(lrdm->sample(in.init_depth, in.hidden, torch::randn({1, 1, 58, 76}), 1), c10::Error);
}

TEST(Lrdm, OfficialGridTakesNoiseOnTheFixedGrid) {
  torch::NoGradGuard no_grad;
  auto o = small_options();
  o.grid = diffusion::DiffusionGrid::kOfficial;
  o.init = diffusion::DiffusionInit::kNoise;
  Lrdm lrdm(o, kHidden);
  const auto in = make_inputs(1, 57, 76);
  const auto noise = torch::randn({1, 1, 64, 64});
  const auto a = lrdm->sample(in.init_depth, in.hidden, noise, 1);
  const auto b = lrdm->sample(in.init_depth, in.hidden, noise, 2);
  EXPECT_EQ(a.sizes(), torch::IntArrayRef({1, 1, 57, 76}));
  EXPECT_TRUE(torch::equal(a, b));  // eta = 0: the given noise is the only randomness
  EXPECT_THROW(lrdm->sample(in.init_depth, in.hidden, torch::randn({1, 1, 57, 76}), 1), c10::Error);
}

TEST(Lrdm, SampleIsTheComposedPipeline) {
  torch::NoGradGuard no_grad;
  for (auto grid_policy : {diffusion::DiffusionGrid::kNative, diffusion::DiffusionGrid::kOfficial}) {
    auto o = small_options();
    o.grid = grid_policy;
    o.init = diffusion::DiffusionInit::kNoise;
    o.official_grid_height = 16;
    o.official_grid_width = 20;
    Lrdm lrdm(o, kHidden);
    const auto in = make_inputs(2, 13, 18, 9);
    const auto grid = lrdm->unet_grid(13, 18);
    const auto noise = torch::randn({2, 1, grid.height(), grid.width()});
    const auto depth = lrdm->sample(in.init_depth, in.hidden, noise, 0);
    const auto c_n = lrdm->condition(in.init_depth, in.hidden);
    const auto x0 = lrdm->sampler().sample(
        [&](const torch::Tensor& x, const torch::Tensor& t) { return lrdm->unet()->forward(x, t); },
        grid.to_grid(c_n), noise);
    const auto range = quantile_range(in.init_depth, 0.02, 0.98, o.quantile_scope);
    EXPECT_TRUE(torch::equal(depth, denormalize(grid.to_native(x0), range))) << static_cast<int>(grid_policy);
  }
}

TEST(Lrdm, CoarseDepthInitWithAPerfectDenoiserReturnsTheCoarseDepth) {
  // eps = 0 and zero noise: x_T = sqrt(a_t1) x0, DDIM returns x0, de-normalised back to init_depth.
  torch::NoGradGuard no_grad;
  auto o = small_options();
  o.init = diffusion::DiffusionInit::kCoarseDepth;
  o.grid = diffusion::DiffusionGrid::kNative;
  Lrdm lrdm(o, kHidden);
  zero_unet_output(lrdm);
  const auto in = make_inputs(2, 13, 18);
  const auto grid = lrdm->unet_grid(13, 18);
  const auto depth = lrdm->sample(in.init_depth, in.hidden, torch::zeros({2, 1, grid.height(), grid.width()}), 0);
  EXPECT_TRUE(torch::allclose(depth, in.init_depth, 1e-4, 1e-3));
  // The same with noise init starts from 0 and lands on the middle of the 2-98 % range.
  o.init = diffusion::DiffusionInit::kNoise;
  Lrdm from_noise(o, kHidden);
  zero_unet_output(from_noise);
  const auto mid = from_noise->sample(in.init_depth, in.hidden, torch::zeros({2, 1, grid.height(), grid.width()}), 0);
  const auto range = quantile_range(in.init_depth, 0.02, 0.98, o.quantile_scope);
  EXPECT_TRUE(torch::allclose(mid, ((range.low + range.high) / 2).reshape({2, 1, 1, 1}).expand_as(mid)));
}

TEST(Lrdm, ALateStartStepKeepsTheCoarseDepthAnEarlyOneDoesNot) {
  // With trained-looking noise predictions (random here), starting at t = 9 the coarse depth is
  // 99.9 % of x_T and one DDIM step can only move it by sqrt(1 - a_9) eps; from t = 999 the result
  // is whatever the UNet makes of almost pure noise.
  torch::NoGradGuard no_grad;
  auto o = small_options();
  o.timestep_spacing = TimestepSpacing::kTrailing;
  o.sampling_steps = 1;
  const auto in = make_inputs(1, 16, 20);
  const auto range = quantile_range(in.init_depth, 0.02, 0.98, o.quantile_scope);
  const double span = (range.high - range.low).item<double>();
  torch::manual_seed(4);
  Lrdm lrdm(o, kHidden);
  const auto from_top = lrdm->sample(in.init_depth, in.hidden, c10::nullopt, 7);
  lrdm->set_sampling(1, TimestepSpacing::kTrailing, 9);
  EXPECT_EQ(lrdm->sampler().timesteps(), (std::vector<int64_t>{9}));
  EXPECT_EQ(lrdm->options().start_step, 9);
  const auto from_late = lrdm->sample(in.init_depth, in.hidden, c10::nullopt, 7);
  const double late_error = (from_late - in.init_depth).abs().max().item<double>();
  const double top_error = (from_top - in.init_depth).abs().mean().item<double>();
  EXPECT_LT(late_error, 0.2 * span);
  EXPECT_GT(top_error, 0.1 * span);
}

TEST(Lrdm, SetSamplingRejectsABadScheduleAndKeepsTheOldOne) {
  auto o = small_options();
  o.init = DiffusionInit::kNoise;
  Lrdm lrdm(o, kHidden);
  const auto before = lrdm->sampler().timesteps();
  EXPECT_THROW(lrdm->set_sampling(2, TimestepSpacing::kTrailing, 500), std::invalid_argument);  // noise init
  EXPECT_THROW(lrdm->set_sampling(3, TimestepSpacing::kLeading, 0), std::invalid_argument);     // 1000 % 3
  EXPECT_EQ(lrdm->sampler().timesteps(), before);
  EXPECT_EQ(lrdm->options().sampling_steps, 4);
  lrdm->set_sampling(3, TimestepSpacing::kTrailing, 0);
  EXPECT_EQ(lrdm->sampler().timesteps(), (std::vector<int64_t>{999, 666, 332}));
}

TEST(Lrdm, NoConditionIgnoresTheHiddenState) {
  torch::NoGradGuard no_grad;
  auto o = small_options();
  o.condition = diffusion::DiffusionCondition::kNone;
  Lrdm lrdm(o, kHidden);
  const auto in = make_inputs(1, 8, 8);
  const auto a = lrdm->sample(in.init_depth, in.hidden, c10::nullopt, 5);
  const auto b = lrdm->sample(in.init_depth, torch::randn_like(in.hidden) * 10, c10::nullopt, 5);
  EXPECT_TRUE(torch::equal(a, b));
  EXPECT_TRUE(torch::equal(lrdm->condition(in.init_depth, in.hidden), torch::zeros_like(in.init_depth)));
  o.condition = diffusion::DiffusionCondition::kHidden;
  Lrdm conditioned(o, kHidden);
  EXPECT_FALSE(torch::equal(conditioned->sample(in.init_depth, in.hidden, c10::nullopt, 5),
                            conditioned->sample(in.init_depth, torch::randn_like(in.hidden), c10::nullopt, 5)));
}

TEST(Lrdm, GradientsReachEveryParameter) {
  auto o = small_options();
  o.grid = diffusion::DiffusionGrid::kNative;
  Lrdm lrdm(o, kHidden);
  auto in = make_inputs(2, 7, 9, 3);
  in.init_depth.requires_grad_(true);
  in.hidden.requires_grad_(true);
  const auto depth = lrdm->sample(in.init_depth, in.hidden, c10::nullopt, 43);
  const auto noise = lrdm->predict_noise(in.init_depth, in.hidden, 43);
  const auto loss = depth.square().mean() + (noise.predicted - noise.target).square().mean();
  loss.backward();
  for (const auto& p : lrdm->named_parameters()) {
    ASSERT_TRUE(p.value().grad().defined()) << p.key();
    EXPECT_TRUE(torch::isfinite(p.value().grad()).all().item<bool>()) << p.key();
  }
  for (const auto& t : {in.init_depth, in.hidden}) {
    ASSERT_TRUE(t.grad().defined());
    EXPECT_TRUE(torch::isfinite(t.grad()).all().item<bool>());
    EXPECT_GT(t.grad().abs().sum().item<float>(), 0.0f);
  }
}

TEST(Lrdm, NoisePredictionDrawsAntitheticTimesteps) {
  torch::NoGradGuard no_grad;
  for (auto grid_policy : {diffusion::DiffusionGrid::kNative, diffusion::DiffusionGrid::kOfficial}) {
    auto o = small_options();
    o.grid = grid_policy;
    o.official_grid_height = 8;
    o.official_grid_width = 8;
    Lrdm lrdm(o, kHidden);
    const auto in = make_inputs(3, 7, 9);
    const auto a = lrdm->predict_noise(in.init_depth, in.hidden, 12);
    const auto b = lrdm->predict_noise(in.init_depth, in.hidden, 12);
    EXPECT_EQ(a.predicted.sizes(), torch::IntArrayRef({3, 1, 7, 9}));
    EXPECT_EQ(a.target.sizes(), torch::IntArrayRef({3, 1, 7, 9}));
    ASSERT_EQ(a.timesteps.sizes(), torch::IntArrayRef({3}));
    const auto t = a.timesteps;
    EXPECT_EQ(t[2].item<int64_t>(), 999 - t[0].item<int64_t>());
    EXPECT_GE(t.min().item<int64_t>(), 0);
    EXPECT_LE(t.max().item<int64_t>(), 999);
    EXPECT_TRUE(torch::equal(a.predicted, b.predicted));
    EXPECT_TRUE(torch::equal(a.target, b.target));
    EXPECT_TRUE(torch::equal(a.timesteps, b.timesteps));
    const auto c = lrdm->predict_noise(in.init_depth, in.hidden, 13);
    EXPECT_FALSE(torch::equal(a.target, c.target));
  }
}

TEST(Lrdm, NativeNoiseTargetIsTheUnpaddedPartOfThePaddedDraw) {
  torch::NoGradGuard no_grad;
  auto o = small_options();
  o.grid = diffusion::DiffusionGrid::kNative;
  Lrdm lrdm(o, kHidden);
  const auto in = make_inputs(1, 7, 9);
  const auto prediction = lrdm->predict_noise(in.init_depth, in.hidden, 21);
  // Draw order: t (floor(B/2)+1 integers), then e on the padded 8x12 grid.
  auto generator = make_cpu_generator(21);
  (void)seeded_randint(0, 1000, 1, generator);
  const auto e = seeded_standard_normal({1, 1, 8, 12}, generator, in.init_depth.options());
  EXPECT_TRUE(torch::equal(prediction.target, e.slice(2, 0, 7).slice(3, 0, 9)));
}

TEST(Lrdm, KeepsDoublePrecision) {
  torch::NoGradGuard no_grad;
  Lrdm lrdm(small_options(), kHidden);
  lrdm->to(torch::kFloat64);
  const auto in = make_inputs(1, 8, 8);
  const auto depth = lrdm->sample(in.init_depth.to(torch::kFloat64), in.hidden.to(torch::kFloat64), c10::nullopt, 3);
  EXPECT_EQ(depth.scalar_type(), torch::kFloat64);
  EXPECT_TRUE(torch::isfinite(depth).all().item<bool>());
}

TEST(Lrdm, RejectsBadInput) {
  Lrdm lrdm(small_options(), kHidden);
  const auto in = make_inputs(1, 8, 8);
  EXPECT_THROW(lrdm->sample(in.init_depth, in.hidden.slice(1, 0, 4), c10::nullopt, 0), c10::Error);
  EXPECT_THROW(lrdm->sample(in.init_depth.squeeze(1), in.hidden, c10::nullopt, 0), c10::Error);
  EXPECT_THROW(Lrdm(small_options(), 0), std::invalid_argument);
  auto o = small_options();
  o.grid = diffusion::DiffusionGrid::kOfficial;
  o.official_grid_height = 6;  // not a multiple of 4
  EXPECT_THROW(Lrdm(o, kHidden), std::invalid_argument);
}

}  // namespace
}  // namespace endoddc::diffusion
