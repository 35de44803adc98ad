// What the network accepts as input (NETWORK.md §2, §9.3): the rules the pipeline reads to choose
// its network size, and the one check that EndoDdc and Backbone apply.
#pragma once

#include <cstdint>

#include <torch/torch.h>

namespace endoddc::model {

/// H and W must be multiples of this: the GRU grid is 1/4 of the input and convex upsampling
/// restores exactly 4x.
inline constexpr int64_t kInputMultiple = 4;
/// H and W must be at least this: the encoder's last stage runs at 1/32.
inline constexpr int64_t kMinInputSide = 32;
/// Multiples of this avoid every decoder resize (five stride-2 stages); other multiples of
/// kInputMultiple work through bilinear alignment in the decoder.
inline constexpr int64_t kPreferredInputMultiple = 32;

/// Checks the network input contract: rgb [B,3,H,W] and sparse_depth_mm [B,1,H,W] with the same B, H
/// and W, floating point, both of `parameter`'s dtype and device (the model's weights), H and W
/// multiples of kInputMultiple and at least kMinInputSide. `who` prefixes the message. Throws
/// c10::Error (TORCH_CHECK).
void check_network_inputs(const torch::Tensor& rgb, const torch::Tensor& sparse_depth_mm,
                          const torch::Tensor& parameter, const char* who);

}  // namespace endoddc::model
