// Masked-mean downsampling of sparse or ground-truth depth (NETWORK.md §4.6 `mean`, §11.3 step 2).
#pragma once

#include <torch/torch.h>

#include <cstdint>

namespace endoddc::train {

/// A depth map at 1/r resolution and where it is defined.
struct DownsampledDepth {
  torch::Tensor depth;  ///< [B,C,H/r,W/r], same dtype and device as the input; 0 where no sample
  torch::Tensor valid;  ///< [B,C,H/r,W/r], same dtype as `depth`, exactly 0 or 1
};

/// Mean of the valid samples of each non-overlapping r×r cell.
///
/// `depth`: [B,C,H,W] floating point; `valid`: the same shape (bool or any numeric type, non-zero =
/// valid). H and W must be multiples of `factor` (>= 1). Invalid samples do not enter the mean,
/// whatever their value; a cell without any valid sample gets depth 0 and validity 0.
/// The result is differentiable w.r.t. `depth` (gradients are finite everywhere).
/// Throws c10::Error (TORCH_CHECK) on a contract violation.
DownsampledDepth masked_mean_downsample(const torch::Tensor& depth, const torch::Tensor& valid,
                                        int64_t factor);

/// The same with `valid = depth_mm > kValidDepthThresholdMm` (sparse or GT depth in mm, 0 = none).
DownsampledDepth masked_mean_downsample(const torch::Tensor& depth_mm, int64_t factor);

}  // namespace endoddc::train
