#include "endoddc/model/cbam.h"

namespace endoddc::model {

namespace nn = torch::nn;

namespace {
nn::Conv2d conv3x3_no_bias(int64_t channels) {
  return nn::Conv2d(nn::Conv2dOptions(channels, channels, 3).padding(1).bias(false));
}
}  // namespace

ChannelAttentionImpl::ChannelAttentionImpl(int64_t channels, int64_t ratio) {
  const int64_t hidden = channels / ratio;
  TORCH_CHECK(hidden >= 1, "ChannelAttention: channels / ratio must be >= 1 (", channels, " / ", ratio, ")");
  fc_ = register_module("fc", nn::Sequential(nn::Conv2d(nn::Conv2dOptions(channels, hidden, 1).bias(false)),
                                             nn::ReLU(),
                                             nn::Conv2d(nn::Conv2dOptions(hidden, channels, 1).bias(false))));
}

torch::Tensor ChannelAttentionImpl::forward(const torch::Tensor& x) {
  const auto avg = fc_->forward(x.mean({2, 3}, /*keepdim=*/true));
  const auto max = fc_->forward(std::get<0>(x.flatten(2).max(2, /*keepdim=*/true)).unsqueeze(-1));
  return torch::sigmoid(avg + max);
}

SpatialAttentionImpl::SpatialAttentionImpl() {
  conv1_ = register_module("conv1", nn::Conv2d(nn::Conv2dOptions(2, 1, 7).padding(3).bias(false)));
}

torch::Tensor SpatialAttentionImpl::forward(const torch::Tensor& x) {
  const auto avg = x.mean(1, /*keepdim=*/true);
  const auto max = std::get<0>(x.max(1, /*keepdim=*/true));
  return torch::sigmoid(conv1_->forward(torch::cat({avg, max}, 1)));
}

CbamBlockImpl::CbamBlockImpl(int64_t channels, int64_t ratio) {
  conv1_ = register_module("conv1", conv3x3_no_bias(channels));
  bn1_ = register_module("bn1", nn::BatchNorm2d(channels));
  conv2_ = register_module("conv2", conv3x3_no_bias(channels));
  bn2_ = register_module("bn2", nn::BatchNorm2d(channels));
  ca_ = register_module("ca", ChannelAttention(channels, ratio));
  sa_ = register_module("sa", SpatialAttention());
}

torch::Tensor CbamBlockImpl::forward(const torch::Tensor& x) {
  auto out = torch::relu(bn1_->forward(conv1_->forward(x)));
  out = bn2_->forward(conv2_->forward(out));
  out = ca_->forward(out) * out;
  out = sa_->forward(out) * out;
  return torch::relu(out + x);
}

}  // namespace endoddc::model
