// Convex (RAFT-style) upsampling of a low-resolution depth map (NETWORK.md §5).
#pragma once

#include <torch/torch.h>

namespace endoddc::model {

/// depth [B,1,h,w], mask [B,9*r*r,h,w] logits -> [B,1,r*h,r*w].
/// out[r*y+i, r*x+j] = Σ_k softmax_k(mask[k*r*r + i*r + j, y, x]) · depth_zero_padded[y+ky-1, x+kx-1],
/// k = 3*ky + kx. The zero padding pulls border outputs towards 0 unless the mask learns otherwise,
/// exactly as the reference.
torch::Tensor convex_upsample(const torch::Tensor& depth, const torch::Tensor& mask, int64_t rate);

}  // namespace endoddc::model
