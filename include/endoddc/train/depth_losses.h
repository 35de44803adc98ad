// Training losses of EndoDDC (NETWORK.md §11.2-11.4, §9.4-9), reduced exactly as the reference.
//
// Every loss returns a 0-dim tensor with the dtype and device of its inputs and is differentiable
// w.r.t. the predictions (gradients are finite; the ground truth is never differentiated).
// Contract violations (shapes, dtypes, empty lists, parameters out of range) throw c10::Error
// (TORCH_CHECK).
#pragma once

#include <torch/torch.h>

#include <cstdint>
#include <vector>

namespace endoddc::train {

/// γ-weighted sequence L1 loss on full-resolution depth predictions (SeqL1).
///
/// `predictions_mm`: N >= 1 tensors [B,1,H,W] in mm (e.g. the N post-SPN maps, oldest first);
/// `gt_mm`: [B,1,H,W] in mm, 0 = invalid. GT and predictions are clamped to [0, max_depth_mm];
/// the mask is `clamped gt > kValidDepthThresholdMm` (so GT beyond max_depth is still supervised,
/// at max_depth). With `L_k[b] = Σ mask·|p_k − gt| / (Σ mask + kDepthEpsilon)` per sample, the loss
/// is `Σ_k γ^(N−1−k) Σ_b L_k[b]`: a sum over samples, not a mean (the trainer divides the total by
/// the batch size, see combine_losses). A sample without valid GT contributes 0.
torch::Tensor seq_l1_loss(const std::vector<torch::Tensor>& predictions_mm,
                          const torch::Tensor& gt_mm, double max_depth_mm, double gamma);

/// Same as seq_l1_loss with squared errors (SeqL2).
torch::Tensor seq_l2_loss(const std::vector<torch::Tensor>& predictions_mm,
                          const torch::Tensor& gt_mm, double max_depth_mm, double gamma);

/// γ-weighted L1 loss on depth gradients at 1/r resolution (SeqGradL1).
///
/// `log_or_linear_grads`: N >= 1 tensors [B,2,H/r,W/r], channel 0 = forward difference along x
/// (columns), channel 1 = along y (rows), in log-depth per cell if `log_depth`, else in mm per
/// cell. `gt_mm`: [B,1,H,W]; `downsample` = r must be 2 or 4 and divide H and W. The GT is clamped
/// to [0, max_depth_mm], masked (> kValidDepthThresholdMm), reduced to 1/r by
/// masked_mean_downsample, log-transformed where valid if `log_depth` (0 elsewhere), and
/// differentiated by forward differences; a difference is valid where both cells are (the first
/// column of channel 0 and the first row of channel 1 never are). Per sample, the masked mean of
/// |G_k − g| over both channels (denominator + kDepthEpsilon), then `Σ_k γ^(N−1−k) Σ_b`.
torch::Tensor seq_grad_l1_loss(const std::vector<torch::Tensor>& log_or_linear_grads,
                               const torch::Tensor& gt_mm, double max_depth_mm, double gamma,
                               bool log_depth, int64_t downsample);

/// Diffusion noise loss: mean((predicted − target)²) over all elements. Shapes must be equal.
torch::Tensor noise_loss(const torch::Tensor& predicted, const torch::Tensor& target);

/// Weights of the four terms (the EndoDDC training script's values).
struct LossWeights {
  double l1 = 1.0;
  double l2 = 1.0;
  double grad = 10.0;
  double noise = 10.0;
  /// L1 + L2 of the last prediction after the pipeline's sample correction and fine detail
  /// (train/deployed_depth.h), the depth the pipeline publishes; 0 (the reference) = not computed.
  double deployed = 0.0;
};

/// The terms as the reference logs and optimises them: each field is `weight · raw / batch_size`,
/// and `total = l1 + l2 + grad + noise + deployed` is what backward() is called on (deployed is 0
/// in the reference recipe). All are 0-dim tensors.
struct LossTerms {
  torch::Tensor l1, l2, grad, noise, deployed, total;
};

/// Weights the raw losses and divides every term by `batch_size` (> 0), as the reference trainer
/// does after summing (NETWORK.md §11.4). The Seq losses are sums over samples, so they become
/// batch means; the noise loss is already a mean, so its effective weight is `noise / batch_size`
/// (NETWORK.md §9.4-9). `batch_size` is the configured per-process batch size.
/// A raw term may be undefined (not computed, e.g. no diffusion pass, or `raw_deployed` with its
/// weight 0): it then counts as 0. Defined terms must be 0-dim or one-element tensors.
LossTerms combine_losses(const torch::Tensor& raw_l1, const torch::Tensor& raw_l2,
                         const torch::Tensor& raw_grad, const torch::Tensor& raw_noise,
                         const LossWeights& weights, int64_t batch_size,
                         const torch::Tensor& raw_deployed = torch::Tensor());

}  // namespace endoddc::train
