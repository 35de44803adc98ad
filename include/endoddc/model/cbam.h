// CBAM residual block (resnet_cbam.BasicBlock of the reference): two 3x3 convs with BatchNorm,
// channel attention, spatial attention, identity residual. Shape-preserving: [B,C,H,W] -> [B,C,H,W].
#pragma once

#include <torch/torch.h>

namespace endoddc::model {

/// sigmoid(MLP(avgpool x) + MLP(maxpool x)), MLP = 1x1 conv C->C/ratio, ReLU, 1x1 conv C/ratio->C
/// (no biases, shared by both paths). Registered as `fc.{0,2}`. Returns the [B,C,1,1] gate.
class ChannelAttentionImpl : public torch::nn::Module {
 public:
  ChannelAttentionImpl(int64_t channels, int64_t ratio);
  torch::Tensor forward(const torch::Tensor& x);

 private:
  torch::nn::Sequential fc_{nullptr};
};
TORCH_MODULE(ChannelAttention);

/// sigmoid(conv7x7([mean_c x; max_c x])) (`conv1`, no bias). Returns the [B,1,H,W] gate.
class SpatialAttentionImpl : public torch::nn::Module {
 public:
  SpatialAttentionImpl();
  torch::Tensor forward(const torch::Tensor& x);

 private:
  torch::nn::Conv2d conv1_{nullptr};
};
TORCH_MODULE(SpatialAttention);

/// relu(sa(ca(bn2(conv2(relu(bn1(conv1 x)))))) + x) with the attention gates applied multiplicatively.
class CbamBlockImpl : public torch::nn::Module {
 public:
  CbamBlockImpl(int64_t channels, int64_t ratio);
  torch::Tensor forward(const torch::Tensor& x);

 private:
  torch::nn::Conv2d conv1_{nullptr}, conv2_{nullptr};
  torch::nn::BatchNorm2d bn1_{nullptr}, bn2_{nullptr};
  ChannelAttention ca_{nullptr};
  SpatialAttention sa_{nullptr};
};
TORCH_MODULE(CbamBlock);

}  // namespace endoddc::model
