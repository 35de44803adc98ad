// Quantile normalisation of a map to [-1, 1] and its inverse (NETWORK.md §6.2).
#pragma once

#include <torch/torch.h>

#include "endoddc/diffusion/diffusion_options.h"

namespace endoddc::diffusion {

/// Smallest span high - low that normalize() divides by. The reference has no epsilon and divides by
/// zero on a constant map; clamping keeps a constant map finite (it normalises to -1) and leaves every
/// other map unchanged.
inline constexpr double kMinQuantileSpan = 1e-6;

/// The low/high quantiles of a map: shape [B] (QuantileScope::kSample, one pair per sample) or [1]
/// (kBatch, one pair over the whole tensor), dtype and device of the map.
struct QuantileRange {
  torch::Tensor low;
  torch::Tensor high;
};

/// Quantiles of `x` ([B, ...], floating point, any device) with torch::quantile's linear
/// interpolation, q_low < q_high in [0, 1]. kSample takes them over each sample's elements, kBatch
/// over the flattened tensor, batch included (the reference; equal to kSample at B = 1).
/// Half/bfloat16 maps are sorted in float32; the range is returned in the map's dtype, except under
/// autocast, where it stays float32 so the normalisation around the UNet computes in float32.
/// Differentiable. TORCH_CHECK on an empty or non-floating tensor or bad quantile levels.
QuantileRange quantile_range(const torch::Tensor& x, double q_low, double q_high, diffusion::QuantileScope scope);

/// ((x - low) / max(high - low, kMinQuantileSpan) - 0.5) * 2: low maps to -1, high to +1, no clipping.
/// `x` is [B, ...]; the range is [B] or [1] (broadcast over the other dimensions).
torch::Tensor normalize(const torch::Tensor& x, const QuantileRange& range);

/// Inverse of normalize(): (y / 2 + 0.5) * (high - low) + low (no clamp needed; a zero span gives low).
torch::Tensor denormalize(const torch::Tensor& y, const QuantileRange& range);

}  // namespace endoddc::diffusion
