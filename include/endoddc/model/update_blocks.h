// The two ConvGRU update blocks of the Depth-Grad fusion (NETWORK.md §4), both at 1/4 resolution.
#pragma once

#include <torch/torch.h>

#include "endoddc/model/model_options.h"
#include "endoddc/model/sep_conv_gru.h"

namespace endoddc::model {

/// conv3x3 -> ReLU -> conv3x3 (`conv1`, `conv2`, with biases): hidden -> out channels.
class ConvHeadImpl : public torch::nn::Module {
 public:
  ConvHeadImpl(int64_t in_channels, int64_t hidden_channels, int64_t out_channels);
  torch::Tensor forward(const torch::Tensor& x);

 private:
  torch::nn::Conv2d conv1_{nullptr}, conv2_{nullptr};
};
TORCH_MODULE(ConvHead);

/// Convex-upsampling mask head (`mask.{0,2}`): conv3x3 -> ReLU -> conv1x1 to 9*r*r channels.
torch::nn::Sequential make_mask_head(int64_t hidden_dim, int64_t mask_channels, int64_t rate);

/// Encoder of depth and gradients: [relu(conv(cat(d-path, g-path))); depth; grad], hidden_dim channels.
class DepthGradEncoderImpl : public torch::nn::Module {
 public:
  DepthGradEncoderImpl(int64_t out_channels, const UpdateBlockOptions& options);
  torch::Tensor forward(const torch::Tensor& depth, const torch::Tensor& depth_grad);

 private:
  torch::nn::Conv2d convd1_{nullptr}, convd2_{nullptr}, convg1_{nullptr}, convg2_{nullptr}, conv_{nullptr};
};
TORCH_MODULE(DepthGradEncoder);

/// Encoder of depth alone: [relu(conv(relu(convd2(relu(convd1 d))))); depth], hidden_dim channels.
class DepthEncoderImpl : public torch::nn::Module {
 public:
  DepthEncoderImpl(int64_t out_channels, const UpdateBlockOptions& options);
  torch::Tensor forward(const torch::Tensor& depth);

 private:
  torch::nn::Conv2d convd1_{nullptr}, convd2_{nullptr}, conv_{nullptr};
};
TORCH_MODULE(DepthEncoder);

/// Gradient block `update_block` (reference BasicUpdateBlock with conf_min = 1: no confidence head).
/// Its outputs never reach the depth; it exists for the gradient loss in training.
class GradientUpdateBlockImpl : public torch::nn::Module {
 public:
  GradientUpdateBlockImpl(const ModelOptions& options, int64_t rate);
  struct Output {
    torch::Tensor hidden;            // [B,hidden,h,w]
    torch::Tensor up_mask;           // [B,9*r*r,h,w] (unused by the model, kept for checkpoints)
    torch::Tensor delta_depth_grad;  // [B,2,h,w] channel 0 along x (width), 1 along y (height)
  };
  /// hidden [B,hidden,h,w], context [B,context,h,w], depth [B,1,h,w] (whitened), depth_grad [B,2,h,w].
  Output forward(const torch::Tensor& hidden, const torch::Tensor& context, const torch::Tensor& depth,
                 const torch::Tensor& depth_grad, bool with_mask = true);

 private:
  DepthGradEncoder encoder_{nullptr};
  SepConvGru gru_{nullptr};
  ConvHead depth_grad_head_{nullptr};
  torch::nn::Sequential mask_{nullptr};
};
TORCH_MODULE(GradientUpdateBlock);

/// Depth block `update_depth` (reference DirectDepthUpdateBlock): its mask drives the upsampling.
class DepthUpdateBlockImpl : public torch::nn::Module {
 public:
  DepthUpdateBlockImpl(const ModelOptions& options, int64_t rate);
  struct Output {
    torch::Tensor hidden;       // [B,hidden,h,w]
    torch::Tensor up_mask;      // [B,9*r*r,h,w] convex-upsampling logits (undefined if not asked)
    torch::Tensor delta_depth;  // [B,1,h,w] (undefined if not asked)
  };
  /// hidden [B,hidden,h,w], context [B,context,h,w], depth [B,1,h,w] (whitened).
  Output forward(const torch::Tensor& hidden, const torch::Tensor& context, const torch::Tensor& depth,
                 bool with_mask = true, bool with_delta = true);

 private:
  DepthEncoder encoder_{nullptr};
  SepConvGru gru_{nullptr};
  ConvHead depth_head_{nullptr};
  torch::nn::Sequential mask_{nullptr};
};
TORCH_MODULE(DepthUpdateBlock);

}  // namespace endoddc::model
