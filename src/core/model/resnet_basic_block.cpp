#include "endoddc/model/resnet_basic_block.h"

namespace endoddc::model {

namespace nn = torch::nn;

ResnetBasicBlockImpl::ResnetBasicBlockImpl(int64_t in_channels, int64_t out_channels, int64_t stride) {
  conv1_ = register_module(
      "conv1", nn::Conv2d(nn::Conv2dOptions(in_channels, out_channels, 3).stride(stride).padding(1).bias(false)));
  bn1_ = register_module("bn1", nn::BatchNorm2d(out_channels));
  conv2_ = register_module("conv2",
                           nn::Conv2d(nn::Conv2dOptions(out_channels, out_channels, 3).padding(1).bias(false)));
  bn2_ = register_module("bn2", nn::BatchNorm2d(out_channels));
  if (stride != 1 || in_channels != out_channels) {
    downsample_ = register_module(
        "downsample",
        nn::Sequential(nn::Conv2d(nn::Conv2dOptions(in_channels, out_channels, 1).stride(stride).bias(false)),
                       nn::BatchNorm2d(out_channels)));
  }
}

torch::Tensor ResnetBasicBlockImpl::forward(const torch::Tensor& x) {
  auto out = torch::relu(bn1_->forward(conv1_->forward(x)));
  out = bn2_->forward(conv2_->forward(out));
  const auto shortcut = downsample_ ? downsample_->forward(x) : x;
  return torch::relu(out + shortcut);
}

torch::nn::Sequential make_resnet_layer(int64_t in_channels, int64_t out_channels, int64_t blocks,
                                        int64_t stride) {
  nn::Sequential layer;
  layer->push_back(ResnetBasicBlock(in_channels, out_channels, stride));
  for (int64_t i = 1; i < blocks; ++i) layer->push_back(ResnetBasicBlock(out_channels, out_channels, 1));
  return layer;
}

}  // namespace endoddc::model
