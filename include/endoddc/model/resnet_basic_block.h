// torchvision's ResNet BasicBlock (used for resnet34 layer1/layer2 in the encoder head).
#pragma once

#include <torch/torch.h>

namespace endoddc::model {

/// relu(bn2(conv2(relu(bn1(conv1 x)))) + shortcut(x)); shortcut = `downsample` (1x1 conv stride s +
/// BatchNorm) when the stride or width changes, else identity. [B,Cin,H,W] -> [B,Cout,H/s,W/s].
class ResnetBasicBlockImpl : public torch::nn::Module {
 public:
  ResnetBasicBlockImpl(int64_t in_channels, int64_t out_channels, int64_t stride);
  torch::Tensor forward(const torch::Tensor& x);

 private:
  torch::nn::Conv2d conv1_{nullptr}, conv2_{nullptr};
  torch::nn::BatchNorm2d bn1_{nullptr}, bn2_{nullptr};
  torch::nn::Sequential downsample_{nullptr};
};
TORCH_MODULE(ResnetBasicBlock);

/// A torchvision ResNet layer: `blocks` BasicBlocks, the first with `stride`.
torch::nn::Sequential make_resnet_layer(int64_t in_channels, int64_t out_channels, int64_t blocks,
                                        int64_t stride);

}  // namespace endoddc::model
