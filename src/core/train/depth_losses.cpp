#include "endoddc/train/depth_losses.h"

#include <cmath>

#include "endoddc/train/depth_downsample.h"
#include "endoddc/common/depth_constants.h"

namespace endoddc::train {

namespace F = torch::nn::functional;
using torch::indexing::None;
using torch::indexing::Slice;

namespace {

void check_gt(const torch::Tensor& gt_mm, double max_depth_mm, double gamma, const char* who) {
  TORCH_CHECK(gt_mm.defined(), who, ": undefined ground truth");
  TORCH_CHECK(gt_mm.dim() == 4 && gt_mm.size(1) == 1, who, ": gt_mm must be [B,1,H,W], got ",
              gt_mm.sizes());
  TORCH_CHECK(gt_mm.is_floating_point(), who, ": gt_mm must be floating point");
  TORCH_CHECK(max_depth_mm > 0.0, who, ": max_depth_mm must be > 0, got ", max_depth_mm);
  TORCH_CHECK(gamma > 0.0, who, ": gamma must be > 0, got ", gamma);
}

void check_prediction(const torch::Tensor& prediction, const torch::Tensor& gt, size_t k,
                      at::IntArrayRef expected_sizes, const char* who) {
  TORCH_CHECK(prediction.defined(), who, ": prediction ", k, " is undefined");
  TORCH_CHECK(prediction.sizes() == expected_sizes, who, ": prediction ", k, " has shape ",
              prediction.sizes(), ", expected ", expected_sizes);
  TORCH_CHECK(prediction.scalar_type() == gt.scalar_type(), who, ": prediction ", k, " is ",
              prediction.scalar_type(), " but the ground truth is ", gt.scalar_type());
  TORCH_CHECK(prediction.device() == gt.device(), who, ": prediction ", k, " is on ",
              prediction.device(), " but the ground truth is on ", gt.device());
}

// Σ_k γ^(N−1−k) Σ_b [Σ mask·err_k / (Σ mask + ε)], sums per sample over dims 1..3: the newest
// prediction weighs 1, each older one γ times less. `error_of(k)` is the unmasked elementwise
// error.
template <typename ErrorFn>
torch::Tensor sequence_masked_mean(int64_t n, double gamma, const torch::Tensor& mask,
                                   ErrorFn error_of) {
  const auto num_valid = mask.sum({1, 2, 3});  // [B]
  torch::Tensor loss = torch::zeros({}, mask.options());
  for (int64_t k = 0; k < n; ++k) {
    const double weight = std::pow(gamma, static_cast<double>(n - 1 - k));
    const auto per_sample = (error_of(k) * mask).sum({1, 2, 3}) / (num_valid + kDepthEpsilon);
    loss = loss + weight * per_sample.sum();
  }
  return loss;
}

torch::Tensor seq_depth_loss(const std::vector<torch::Tensor>& predictions_mm,
                             const torch::Tensor& gt_mm, double max_depth_mm, double gamma,
                             bool squared, const char* who) {
  check_gt(gt_mm, max_depth_mm, gamma, who);
  TORCH_CHECK(!predictions_mm.empty(), who, ": no predictions");
  for (size_t k = 0; k < predictions_mm.size(); ++k)
    check_prediction(predictions_mm[k], gt_mm, k, gt_mm.sizes(), who);

  const auto gt = gt_mm.detach().clamp(0.0, max_depth_mm);               // [B,1,H,W]
  const auto mask = (gt > kValidDepthThresholdMm).to(gt.scalar_type());  // [B,1,H,W], 0/1
  return sequence_masked_mean(static_cast<int64_t>(predictions_mm.size()), gamma, mask,
                              [&](int64_t k) {
                                const auto diff = predictions_mm[k].clamp(0.0, max_depth_mm) - gt;
                                return squared ? diff * diff : diff.abs();
                              });
}

}  // namespace

torch::Tensor seq_l1_loss(const std::vector<torch::Tensor>& predictions_mm,
                          const torch::Tensor& gt_mm, double max_depth_mm, double gamma) {
  return seq_depth_loss(predictions_mm, gt_mm, max_depth_mm, gamma, /*squared=*/false,
                        "seq_l1_loss");
}

torch::Tensor seq_l2_loss(const std::vector<torch::Tensor>& predictions_mm,
                          const torch::Tensor& gt_mm, double max_depth_mm, double gamma) {
  return seq_depth_loss(predictions_mm, gt_mm, max_depth_mm, gamma, /*squared=*/true,
                        "seq_l2_loss");
}

torch::Tensor seq_grad_l1_loss(const std::vector<torch::Tensor>& log_or_linear_grads,
                               const torch::Tensor& gt_mm, double max_depth_mm, double gamma,
                               bool log_depth, int64_t downsample) {
  constexpr const char* who = "seq_grad_l1_loss";
  check_gt(gt_mm, max_depth_mm, gamma, who);
  TORCH_CHECK(downsample == 2 || downsample == 4, who, ": downsample must be 2 or 4, got ",
              downsample);
  TORCH_CHECK(gt_mm.size(2) % downsample == 0 && gt_mm.size(3) % downsample == 0, who, ": GT size ",
              gt_mm.size(2), "x", gt_mm.size(3), " is not a multiple of ", downsample);
  TORCH_CHECK(!log_or_linear_grads.empty(), who, ": no predictions");
  const int64_t batch = gt_mm.size(0);
  const int64_t h = gt_mm.size(2) / downsample;
  const int64_t w = gt_mm.size(3) / downsample;
  const std::vector<int64_t> grad_sizes{batch, 2, h, w};
  for (size_t k = 0; k < log_or_linear_grads.size(); ++k)
    check_prediction(log_or_linear_grads[k], gt_mm, k, grad_sizes, who);

  const auto gt = gt_mm.detach().clamp(0.0, max_depth_mm);  // [B,1,H,W]
  const auto low = masked_mean_downsample(gt, gt > kValidDepthThresholdMm, downsample);
  const auto& valid = low.valid;    // [B,1,H/r,W/r], 0/1
  torch::Tensor depth = low.depth;  // [B,1,H/r,W/r], 0 where invalid
  if (log_depth) {
    // log of the valid cells only (the reference takes log everywhere, then zeroes -inf cells).
    const auto has_sample = valid > 0;
    const auto safe_depth = torch::where(has_sample, depth, torch::ones_like(depth));
    depth = torch::where(has_sample, torch::log(safe_depth), torch::zeros_like(depth));
  }

  // Forward differences; the first column (x) / row (y) has no left / upper neighbour and is
  // padded with 0 in both the gradient and its mask.
  const auto dx = depth.index({Slice(), Slice(), Slice(), Slice(1, None)}) -
                  depth.index({Slice(), Slice(), Slice(), Slice(None, -1)});
  const auto mx = valid.index({Slice(), Slice(), Slice(), Slice(1, None)}) *
                  valid.index({Slice(), Slice(), Slice(), Slice(None, -1)});
  const auto dy = depth.index({Slice(), Slice(), Slice(1, None), Slice()}) -
                  depth.index({Slice(), Slice(), Slice(None, -1), Slice()});
  const auto my = valid.index({Slice(), Slice(), Slice(1, None), Slice()}) *
                  valid.index({Slice(), Slice(), Slice(None, -1), Slice()});
  const auto pad_x = F::PadFuncOptions({1, 0, 0, 0});
  const auto pad_y = F::PadFuncOptions({0, 0, 1, 0});
  const auto gt_grad = torch::cat({F::pad(dx, pad_x), F::pad(dy, pad_y)}, 1);    // [B,2,h,w]
  const auto grad_mask = torch::cat({F::pad(mx, pad_x), F::pad(my, pad_y)}, 1);  // [B,2,h,w]
  return sequence_masked_mean(static_cast<int64_t>(log_or_linear_grads.size()), gamma, grad_mask,
                              [&](int64_t k) { return (log_or_linear_grads[k] - gt_grad).abs(); });
}

torch::Tensor noise_loss(const torch::Tensor& predicted, const torch::Tensor& target) {
  TORCH_CHECK(predicted.defined() && target.defined(), "noise_loss: undefined tensor");
  TORCH_CHECK(predicted.sizes() == target.sizes(), "noise_loss: predicted ", predicted.sizes(),
              " and target ", target.sizes(), " differ in shape");
  TORCH_CHECK(predicted.is_floating_point(), "noise_loss: predicted must be floating point");
  TORCH_CHECK(predicted.numel() > 0, "noise_loss: empty tensors");
  const auto diff = predicted - target;
  return (diff * diff).mean();
}

LossTerms combine_losses(const torch::Tensor& raw_l1, const torch::Tensor& raw_l2,
                         const torch::Tensor& raw_grad, const torch::Tensor& raw_noise,
                         const LossWeights& weights, int64_t batch_size, const torch::Tensor& raw_deployed) {
  TORCH_CHECK(batch_size > 0, "combine_losses: batch_size must be > 0, got ", batch_size);
  const torch::Tensor* any = nullptr;
  for (const auto* raw : {&raw_l1, &raw_l2, &raw_grad, &raw_noise, &raw_deployed}) {
    if (!raw->defined()) continue;
    TORCH_CHECK(raw->numel() == 1, "combine_losses: a loss term must hold one value, got shape ",
                raw->sizes());
    if (any == nullptr) any = raw;
  }
  TORCH_CHECK(any != nullptr, "combine_losses: every loss term is undefined");

  const auto batch = static_cast<double>(batch_size);
  const auto term = [&](const torch::Tensor& raw, double weight) {
    if (!raw.defined()) return torch::zeros({}, any->options());
    return raw.reshape({}) * weight / batch;  // weighted, then divided, as the reference
  };
  LossTerms terms;
  terms.l1 = term(raw_l1, weights.l1);
  terms.l2 = term(raw_l2, weights.l2);
  terms.grad = term(raw_grad, weights.grad);
  terms.noise = term(raw_noise, weights.noise);
  terms.deployed = term(raw_deployed, weights.deployed);
  terms.total = terms.l1 + terms.l2 + terms.grad + terms.noise + terms.deployed;
  return terms;
}

}  // namespace endoddc::train
