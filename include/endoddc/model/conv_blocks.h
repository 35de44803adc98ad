// Small convolution building blocks shared by the backbone and the heads.
//
// They return a Sequential (ConvBlock) so that the registered indices equal the reference's
// (`<name>.0` conv, `<name>.1` BatchNorm, the ReLU occupying the next index).
#pragma once

#include <torch/torch.h>

namespace endoddc::model {

/// A Sequential with a concrete forward, so it can itself sit inside another Sequential.
class ConvBlockImpl : public torch::nn::SequentialImpl {
 public:
  using SequentialImpl::SequentialImpl;
  torch::Tensor forward(const torch::Tensor& x) { return SequentialImpl::forward(x); }
};
TORCH_MODULE(ConvBlock);

/// Conv2d(k, stride, pad; bias iff !bn) [+ BatchNorm2d(eps 1e-5)] [+ ReLU]. Kernel must be odd.
ConvBlock conv_bn_relu(int64_t in_channels, int64_t out_channels, int64_t kernel, int64_t stride,
                                   int64_t padding, bool batch_norm = true, bool relu = true);

/// ConvTranspose2d(3, stride 2, pad 1, output_padding 1, no bias) + BatchNorm2d + ReLU: exactly 2x the
/// input size. Weight layout (in, out, 3, 3).
ConvBlock convt_bn_relu(int64_t in_channels, int64_t out_channels);

/// Bilinear-resize `decoder` (align_corners = true) to the spatial size of `encoder`, then concatenate
/// [decoder, encoder] on channels. The resize is an identity when the sizes already match.
torch::Tensor concat_resized(const torch::Tensor& decoder, const torch::Tensor& encoder);

}  // namespace endoddc::model
