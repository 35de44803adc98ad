#include "endoddc/model/conv_blocks.h"

namespace endoddc::model {

namespace nn = torch::nn;
namespace F = torch::nn::functional;

ConvBlock conv_bn_relu(int64_t in_channels, int64_t out_channels, int64_t kernel, int64_t stride,
                                   int64_t padding, bool batch_norm, bool relu) {
  TORCH_CHECK(kernel % 2 == 1, "conv_bn_relu: kernel size must be odd, got ", kernel);
  ConvBlock seq;
  seq->push_back(nn::Conv2d(
      nn::Conv2dOptions(in_channels, out_channels, kernel).stride(stride).padding(padding).bias(!batch_norm)));
  if (batch_norm) seq->push_back(nn::BatchNorm2d(out_channels));
  if (relu) seq->push_back(nn::ReLU(nn::ReLUOptions().inplace(true)));
  return seq;
}

ConvBlock convt_bn_relu(int64_t in_channels, int64_t out_channels) {
  ConvBlock seq;
  seq->push_back(nn::ConvTranspose2d(
      nn::ConvTranspose2dOptions(in_channels, out_channels, 3).stride(2).padding(1).output_padding(1).bias(false)));
  seq->push_back(nn::BatchNorm2d(out_channels));
  seq->push_back(nn::ReLU(nn::ReLUOptions().inplace(true)));
  return seq;
}

torch::Tensor concat_resized(const torch::Tensor& decoder, const torch::Tensor& encoder) {
  TORCH_CHECK(decoder.dim() == 4 && encoder.dim() == 4, "concat_resized expects NCHW tensors");
  // The reference always interpolates; with equal sizes and align_corners this is an exact copy,
  // so skipping it changes nothing but the cost.
  torch::Tensor resized = decoder;
  if (decoder.size(2) != encoder.size(2) || decoder.size(3) != encoder.size(3)) {
    resized = F::interpolate(decoder, F::InterpolateFuncOptions()
                                          .size(std::vector<int64_t>{encoder.size(2), encoder.size(3)})
                                          .mode(torch::kBilinear)
                                          .align_corners(true));
  }
  return torch::cat({resized, encoder}, 1);
}

}  // namespace endoddc::model
