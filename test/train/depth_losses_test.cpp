// SeqL1 / SeqL2 / SeqGradL1 / noise losses: golden parity with the reference, known values,
// gradients and contract checks.
#include "endoddc/train/depth_losses.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cmath>
#include <string>
#include <vector>

#include "support/golden.h"

namespace endoddc::train {
namespace {

using test::expect_golden_close;
using test::kGoldenTolerance;

// The settings the golden file was produced with (its __metadata__).
constexpr double kMaxDepthMm = 100.0;
constexpr double kDecay = 0.9;
constexpr int kPredictions = 5;

struct GoldenLosses {
  io::TensorFile file;
  std::vector<torch::Tensor> predictions;
  std::vector<torch::Tensor> grads;
};

GoldenLosses load_losses() {
  GoldenLosses g{test::load_golden("losses_metrics.safetensors"), {}, {}};
  EXPECT_EQ(g.file.metadata.at("max_depth"), "100.0");
  EXPECT_EQ(g.file.metadata.at("decay"), "0.9");
  for (int k = 0; k < kPredictions; ++k) {
    g.predictions.push_back(g.file.at("in.pred" + std::to_string(k)));
    g.grads.push_back(g.file.at("in.grad" + std::to_string(k)));
  }
  return g;
}

TEST(SeqLossesGolden, MatchReference) {
  const auto g = load_losses();
  const auto& gt = g.file.at("in.gt");
  expect_golden_close(seq_l1_loss(g.predictions, gt, kMaxDepthMm, kDecay).reshape({1}),
                      g.file.at("out.seq_l1"), kGoldenTolerance, "seq_l1");
  expect_golden_close(seq_l2_loss(g.predictions, gt, kMaxDepthMm, kDecay).reshape({1}),
                      g.file.at("out.seq_l2"), kGoldenTolerance, "seq_l2");
  expect_golden_close(
      seq_grad_l1_loss(g.grads, gt, kMaxDepthMm, kDecay, /*log_depth=*/false, 4).reshape({1}),
      g.file.at("out.seq_grad_l1"), kGoldenTolerance, "seq_grad_l1");
}

TEST(SeqLossesGolden, GammaWeightsTheNewestPredictionMost) {
  // Reversing the list changes the weighting γ^(N−1−k): the golden value is no longer met,
  // which shows the test data discriminates the weighting order.
  const auto g = load_losses();
  std::vector<torch::Tensor> reversed(g.predictions.rbegin(), g.predictions.rend());
  const double expected = g.file.at("out.seq_l1").item<double>();
  const double forward =
      seq_l1_loss(g.predictions, g.file.at("in.gt"), kMaxDepthMm, kDecay).item<double>();
  const double backward =
      seq_l1_loss(reversed, g.file.at("in.gt"), kMaxDepthMm, kDecay).item<double>();
  EXPECT_NEAR(forward, expected, kGoldenTolerance * expected);
  EXPECT_GT(std::abs(backward - expected), 100 * kGoldenTolerance * expected);
}

torch::Tensor make_gt(int64_t b, int64_t h, int64_t w) {
  // Smooth positive depth with some invalid (0) pixels.
  auto gt = 20.0 + 60.0 * torch::rand({b, 1, h, w}, torch::kFloat32);
  gt.index_put_({torch::rand({b, 1, h, w}) < 0.3}, 0.0);
  return gt;
}

TEST(SeqLosses, PerfectPredictionGivesZero) {
  torch::manual_seed(1);
  const auto gt = make_gt(2, 16, 20);
  const std::vector<torch::Tensor> preds{gt.clone(), gt.clone(), gt.clone()};
  EXPECT_EQ(seq_l1_loss(preds, gt, kMaxDepthMm, kDecay).item<double>(), 0.0);
  EXPECT_EQ(seq_l2_loss(preds, gt, kMaxDepthMm, kDecay).item<double>(), 0.0);
}

TEST(SeqLosses, ConstantOffsetGivesWeightedSumOverSamples) {
  torch::manual_seed(2);
  const auto gt = make_gt(3, 16, 20);
  const double offset = 2.5;
  // Offset only where valid, so no clamping boundary is crossed (gt in [20, 80]).
  const std::vector<torch::Tensor> preds{gt + offset, gt + offset};
  const double weights = kDecay + 1.0;  // γ^1 + γ^0
  const double batch = 3.0;             // summed over samples, not averaged
  EXPECT_NEAR(seq_l1_loss(preds, gt, kMaxDepthMm, kDecay).item<double>(), weights * batch * offset,
              1e-4);
  EXPECT_NEAR(seq_l2_loss(preds, gt, kMaxDepthMm, kDecay).item<double>(),
              weights * batch * offset * offset, 1e-3);
}

TEST(SeqLosses, ClampsPredictionAndGroundTruthToMaxDepth) {
  auto gt = torch::full({1, 1, 4, 4}, 150.0f);  // beyond max depth: clamped to 100, supervised
  const std::vector<torch::Tensor> at_max{torch::full({1, 1, 4, 4}, 100.0f)};
  EXPECT_EQ(seq_l1_loss(at_max, gt, kMaxDepthMm, kDecay).item<double>(), 0.0);
  const std::vector<torch::Tensor> far{torch::full({1, 1, 4, 4}, 500.0f)};
  EXPECT_EQ(seq_l1_loss(far, gt, kMaxDepthMm, kDecay).item<double>(), 0.0);
  const std::vector<torch::Tensor> negative{torch::full({1, 1, 4, 4}, -5.0f)};
  EXPECT_NEAR(seq_l1_loss(negative, gt, kMaxDepthMm, kDecay).item<double>(), 100.0, 1e-4);
}

TEST(SeqLosses, SampleWithoutValidPixelsContributesZero) {
  auto gt = torch::zeros({2, 1, 4, 4});
  gt[1].fill_(10.0);
  const std::vector<torch::Tensor> preds{torch::full({2, 1, 4, 4}, 12.0f)};
  EXPECT_NEAR(seq_l1_loss(preds, gt, kMaxDepthMm, kDecay).item<double>(), 2.0, 1e-5);
}

TEST(SeqLosses, GradientsFlowToEveryPrediction) {
  torch::manual_seed(3);
  const auto gt = make_gt(2, 16, 20);
  std::vector<torch::Tensor> preds;
  for (int k = 0; k < 3; ++k) preds.push_back((gt + torch::randn_like(gt)).requires_grad_(true));
  const auto loss =
      seq_l1_loss(preds, gt, kMaxDepthMm, kDecay) + seq_l2_loss(preds, gt, kMaxDepthMm, kDecay);
  loss.backward();
  for (const auto& p : preds) {
    ASSERT_TRUE(p.grad().defined());
    EXPECT_TRUE(torch::isfinite(p.grad()).all().item<bool>());
    EXPECT_GT(p.grad().abs().sum().item<double>(), 0.0);
    // No gradient where the GT is invalid.
    EXPECT_EQ(p.grad().index({gt == 0}).abs().sum().item<double>(), 0.0);
  }
}

TEST(SeqLosses, RejectsBadInputs) {
  const auto gt = torch::ones({2, 1, 8, 8});
  EXPECT_THROW(seq_l1_loss({torch::ones({2, 1, 8, 4})}, gt, kMaxDepthMm, kDecay), c10::Error);
  EXPECT_THROW(
      seq_l2_loss({torch::ones({2, 1, 8, 8})}, torch::ones({2, 8, 8}), kMaxDepthMm, kDecay),
      c10::Error);
  EXPECT_THROW(seq_l1_loss({}, gt, kMaxDepthMm, kDecay), c10::Error);
  EXPECT_THROW(seq_l1_loss({torch::ones({2, 1, 8, 8}, torch::kFloat64)}, gt, kMaxDepthMm, kDecay),
               c10::Error);
  EXPECT_THROW(seq_l1_loss({gt}, gt, 0.0, kDecay), c10::Error);
}

TEST(SeqGradL1Loss, PerfectGradientsGiveZeroAndOtherDownsampleWorks) {
  // A ramp along x and y: at 1/2 resolution its forward differences are known analytically.
  const int64_t h = 8, w = 12;
  const auto ys = torch::arange(h, torch::kFloat32).view({1, 1, h, 1});
  const auto xs = torch::arange(w, torch::kFloat32).view({1, 1, 1, w});
  const auto gt = (10.0 + 2.0 * xs + 3.0 * ys).expand({1, 1, h, w}).contiguous();
  // Cell means step by 2·2 = 4 along x and 3·2 = 6 along y; the first column/row is unsupervised.
  auto grad = torch::zeros({1, 2, h / 2, w / 2});
  grad.index_put_({0, 0}, 4.0);
  grad.index_put_({0, 1}, 6.0);
  EXPECT_NEAR(seq_grad_l1_loss({grad}, gt, kMaxDepthMm, kDecay, false, 2).item<double>(), 0.0,
              1e-5);
  // Wrong by 1 on every supervised element of one channel: mean over both channels' masks.
  auto off = grad.clone();
  off.index_put_({0, 0}, 5.0);
  const double supervised_x = (h / 2) * (w / 2 - 1), supervised_y = (h / 2 - 1) * (w / 2);
  EXPECT_NEAR(seq_grad_l1_loss({off}, gt, kMaxDepthMm, kDecay, false, 2).item<double>(),
              supervised_x / (supervised_x + supervised_y), 1e-5);
}

TEST(SeqGradL1Loss, LogDepthUsesLogRatios) {
  const auto gt =
      torch::tensor({10.0f, 20.0f}).view({1, 1, 1, 2}).repeat_interleave(4, 3).repeat({1, 1, 4, 1});
  // [1,1,4,8] -> 1/4: two cells, 10 and 20.
  auto grad = torch::zeros({1, 2, 1, 2});
  grad.index_put_({0, 0, 0, 1}, std::log(2.0));
  EXPECT_NEAR(seq_grad_l1_loss({grad}, gt, kMaxDepthMm, kDecay, true, 4).item<double>(), 0.0, 1e-6);
  EXPECT_NEAR(seq_grad_l1_loss({grad}, gt, kMaxDepthMm, kDecay, false, 4).item<double>(),
              10.0 - std::log(2.0), 1e-5);
}

TEST(SeqGradL1Loss, GradientsFlowAndContractsHold) {
  torch::manual_seed(4);
  const auto gt = make_gt(2, 16, 20);
  std::vector<torch::Tensor> grads;
  for (int k = 0; k < 2; ++k) grads.push_back(torch::randn({2, 2, 4, 5}).requires_grad_(true));
  seq_grad_l1_loss(grads, gt, kMaxDepthMm, kDecay, true, 4).backward();
  for (const auto& g : grads) {
    ASSERT_TRUE(g.grad().defined());
    EXPECT_TRUE(torch::isfinite(g.grad()).all().item<bool>());
    EXPECT_GT(g.grad().abs().sum().item<double>(), 0.0);
  }
  EXPECT_THROW(seq_grad_l1_loss({torch::zeros({2, 2, 4, 5})}, gt, kMaxDepthMm, kDecay, false, 3),
               c10::Error);
  EXPECT_THROW(seq_grad_l1_loss({torch::zeros({2, 2, 8, 10})}, gt, kMaxDepthMm, kDecay, false, 4),
               c10::Error);
  EXPECT_THROW(seq_grad_l1_loss({torch::zeros({2, 1, 4, 5})}, gt, kMaxDepthMm, kDecay, false, 4),
               c10::Error);
  EXPECT_THROW(seq_grad_l1_loss({torch::zeros({2, 2, 3, 4})}, torch::ones({2, 1, 13, 16}),
                                kMaxDepthMm, kDecay, false, 4),
               c10::Error);
}

TEST(NoiseLoss, IsMeanSquaredError) {
  const auto target = torch::zeros({2, 1, 4, 4});
  auto predicted = torch::zeros({2, 1, 4, 4});
  predicted[0].fill_(2.0);  // half the elements off by 2
  EXPECT_NEAR(noise_loss(predicted, target).item<double>(), 2.0, 1e-6);
  auto p = predicted.clone().requires_grad_(true);
  noise_loss(p, target).backward();
  EXPECT_TRUE(torch::isfinite(p.grad()).all().item<bool>());
  EXPECT_NEAR(p.grad()[0].mean().item<double>(), 2.0 * 2.0 / 32.0, 1e-7);
  EXPECT_THROW(noise_loss(torch::zeros({2, 1, 4, 4}), torch::zeros({2, 1, 4, 3})), c10::Error);
}

TEST(CombineLosses, WeightsAndDividesByBatchSize) {
  const auto terms = combine_losses(torch::tensor(2.0), torch::tensor(3.0), torch::tensor(0.5),
                                    torch::tensor(0.25), LossWeights{}, 5);
  EXPECT_NEAR(terms.l1.item<double>(), 2.0 / 5, 1e-6);
  EXPECT_NEAR(terms.l2.item<double>(), 3.0 / 5, 1e-6);
  EXPECT_NEAR(terms.grad.item<double>(), 10 * 0.5 / 5, 1e-6);
  EXPECT_NEAR(terms.noise.item<double>(), 10 * 0.25 / 5, 1e-6);  // effective weight 10/B
  EXPECT_NEAR(terms.total.item<double>(), (2.0 + 3.0 + 5.0 + 2.5) / 5, 1e-6);
  EXPECT_EQ(terms.total.dim(), 0);

  const auto no_noise = combine_losses(torch::tensor(1.0), torch::tensor(1.0), torch::tensor(1.0),
                                       torch::Tensor(), LossWeights{}, 2);
  EXPECT_EQ(no_noise.noise.item<double>(), 0.0);
  EXPECT_NEAR(no_noise.total.item<double>(), 12.0 / 2, 1e-6);
  EXPECT_THROW(combine_losses(torch::tensor(1.0), torch::tensor(1.0), torch::tensor(1.0),
                              torch::tensor(1.0), LossWeights{}, 0),
               c10::Error);
  EXPECT_THROW(combine_losses(torch::ones({2}), torch::tensor(1.0), torch::tensor(1.0),
                              torch::tensor(1.0), LossWeights{}, 1),
               c10::Error);
}

TEST(CombineLosses, TotalBackpropagatesToPredictions) {
  torch::manual_seed(5);
  const auto gt = make_gt(2, 16, 20);
  auto pred = (gt + torch::randn_like(gt)).requires_grad_(true);
  auto grad = torch::randn({2, 2, 4, 5}).requires_grad_(true);
  auto eps_hat = torch::randn({2, 1, 8, 8}).requires_grad_(true);
  const auto terms = combine_losses(
      seq_l1_loss({pred}, gt, kMaxDepthMm, kDecay), seq_l2_loss({pred}, gt, kMaxDepthMm, kDecay),
      seq_grad_l1_loss({grad}, gt, kMaxDepthMm, kDecay, false, 4),
      noise_loss(eps_hat, torch::randn({2, 1, 8, 8})), LossWeights{}, 2);
  terms.total.backward();
  for (const auto* t : {&pred, &grad, &eps_hat}) {
    ASSERT_TRUE(t->grad().defined());
    EXPECT_TRUE(torch::isfinite(t->grad()).all().item<bool>());
    EXPECT_GT(t->grad().abs().sum().item<double>(), 0.0);
  }
}

}  // namespace
}  // namespace endoddc::train
