#include "endoddc/model/update_blocks.h"

namespace endoddc::model {

namespace nn = torch::nn;

namespace {
nn::Conv2d conv(int64_t in, int64_t out, int64_t kernel) {
  return nn::Conv2d(nn::Conv2dOptions(in, out, kernel).padding(kernel / 2));
}
}  // namespace

ConvHeadImpl::ConvHeadImpl(int64_t in_channels, int64_t hidden_channels, int64_t out_channels) {
  conv1_ = register_module("conv1", conv(in_channels, hidden_channels, 3));
  conv2_ = register_module("conv2", conv(hidden_channels, out_channels, 3));
}

torch::Tensor ConvHeadImpl::forward(const torch::Tensor& x) {
  return conv2_->forward(torch::relu(conv1_->forward(x)));
}

torch::nn::Sequential make_mask_head(int64_t hidden_dim, int64_t mask_channels, int64_t rate) {
  return nn::Sequential(conv(hidden_dim, mask_channels, 3), nn::ReLU(nn::ReLUOptions().inplace(true)),
                        conv(mask_channels, 9 * rate * rate, 1));
}

DepthGradEncoderImpl::DepthGradEncoderImpl(int64_t out_channels, const UpdateBlockOptions& o) {
  convd1_ = register_module("convd1", conv(1, o.encoder_channels, 7));
  convd2_ = register_module("convd2", conv(o.encoder_channels, o.grad_encoder_channels, 3));
  convg1_ = register_module("convg1", conv(2, o.encoder_channels, 7));
  convg2_ = register_module("convg2", conv(o.encoder_channels, o.grad_encoder_channels, 3));
  // The depth (1) and gradient (2) channels are appended raw to complete out_channels.
  conv_ = register_module("conv", conv(2 * o.grad_encoder_channels, out_channels - 3, 3));
}

torch::Tensor DepthGradEncoderImpl::forward(const torch::Tensor& depth, const torch::Tensor& depth_grad) {
  const auto d = torch::relu(convd2_->forward(torch::relu(convd1_->forward(depth))));
  const auto g = torch::relu(convg2_->forward(torch::relu(convg1_->forward(depth_grad))));
  const auto features = torch::relu(conv_->forward(torch::cat({d, g}, 1)));
  return torch::cat({features, depth, depth_grad}, 1);
}

DepthEncoderImpl::DepthEncoderImpl(int64_t out_channels, const UpdateBlockOptions& o) {
  convd1_ = register_module("convd1", conv(1, o.encoder_channels, 7));
  convd2_ = register_module("convd2", conv(o.encoder_channels, o.encoder_channels, 3));
  conv_ = register_module("conv", conv(o.encoder_channels, out_channels - 1, 3));
}

torch::Tensor DepthEncoderImpl::forward(const torch::Tensor& depth) {
  const auto d = torch::relu(convd2_->forward(torch::relu(convd1_->forward(depth))));
  return torch::cat({torch::relu(conv_->forward(d)), depth}, 1);
}

GradientUpdateBlockImpl::GradientUpdateBlockImpl(const ModelOptions& options, int64_t rate) {
  const int64_t hidden = options.hidden_dim;
  encoder_ = register_module("encoder", DepthGradEncoder(hidden, options.update));
  gru_ = register_module("gru", SepConvGru(hidden, options.context_dim + hidden));
  depth_grad_head_ = register_module("depth_grad_head", ConvHead(hidden, options.update.head_channels, 2));
  mask_ = register_module("mask", make_mask_head(hidden, options.update.mask_channels, rate));
}

GradientUpdateBlockImpl::Output GradientUpdateBlockImpl::forward(const torch::Tensor& hidden,
                                                                 const torch::Tensor& context,
                                                                 const torch::Tensor& depth,
                                                                 const torch::Tensor& depth_grad, bool with_mask) {
  const auto features = encoder_->forward(depth, depth_grad);
  Output out;
  out.hidden = gru_->forward(hidden, torch::cat({context, features}, 1));
  out.delta_depth_grad = depth_grad_head_->forward(out.hidden);
  if (with_mask) out.up_mask = mask_->forward(out.hidden);
  return out;
}

DepthUpdateBlockImpl::DepthUpdateBlockImpl(const ModelOptions& options, int64_t rate) {
  const int64_t hidden = options.hidden_dim;
  encoder_ = register_module("encoder", DepthEncoder(hidden, options.update));
  gru_ = register_module("gru", SepConvGru(hidden, options.context_dim + hidden));
  depth_head_ = register_module("depth_head", ConvHead(hidden, options.update.head_channels, 1));
  mask_ = register_module("mask", make_mask_head(hidden, options.update.mask_channels, rate));
}

DepthUpdateBlockImpl::Output DepthUpdateBlockImpl::forward(const torch::Tensor& hidden, const torch::Tensor& context,
                                                           const torch::Tensor& depth, bool with_mask,
                                                           bool with_delta) {
  const auto features = encoder_->forward(depth);
  Output out;
  out.hidden = gru_->forward(hidden, torch::cat({context, features}, 1));
  if (with_delta) out.delta_depth = depth_head_->forward(out.hidden);
  if (with_mask) out.up_mask = mask_->forward(out.hidden);
  return out;
}

}  // namespace endoddc::model
