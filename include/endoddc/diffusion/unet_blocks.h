// Building blocks of the noise-prediction UNet (ermongroup DDIM style, NETWORK.md §6.4).
//
// Every block works on NCHW tensors of any floating dtype and device; registered names equal the
// reference's (norm1, conv1, temb_proj, norm2, dropout, conv2, nin_shortcut; norm, q, k, v, proj_out;
// conv).
#pragma once

#include <cstdint>

#include <torch/torch.h>

namespace endoddc::diffusion {

/// GroupNorm epsilon of every UNet normalisation.
inline constexpr double kUnetGroupNormEps = 1e-6;

/// x * sigmoid(x).
torch::Tensor swish(const torch::Tensor& x);

/// Sinusoidal embedding of float timesteps t [B] -> [B, dim] = [sin(t f), cos(t f)] with
/// f_k = exp(-k ln(10000) / (dim/2 - 1)), k < dim/2 (a zero column is appended for odd dim).
/// Computed on t's device in float32 for any narrower t (bf16 cannot even represent t = 950: it
/// rounds to 952) and in float64 for float64 t, outside any autocast region; the result has that
/// dtype.
/// TORCH_CHECK: t is 1-D and floating, dim >= 4.
torch::Tensor timestep_embedding(const torch::Tensor& t, int64_t dim);

/// Pre-activation residual block with a timestep projection:
/// h = conv1(swish(GN(x))) + temb_proj(swish(temb)); h = conv2(dropout(swish(GN(h))));
/// out = shortcut(x) + h, the shortcut a 1x1 `nin_shortcut` when in != out channels.
class ResnetBlockImpl : public torch::nn::Module {
 public:
  ResnetBlockImpl(int64_t in_channels, int64_t out_channels, int64_t temb_channels, int64_t groups,
                  double dropout);
  /// x [B, in, H, W], temb [B, temb_channels] -> [B, out, H, W].
  torch::Tensor forward(const torch::Tensor& x, const torch::Tensor& temb);

 private:
  torch::nn::GroupNorm norm1_{nullptr};
  torch::nn::Conv2d conv1_{nullptr};
  torch::nn::Linear temb_proj_{nullptr};
  torch::nn::GroupNorm norm2_{nullptr};
  torch::nn::Dropout dropout_{nullptr};
  torch::nn::Conv2d conv2_{nullptr};
  torch::nn::Conv2d nin_shortcut_{nullptr};  // null when in == out
};
TORCH_MODULE(ResnetBlock);

/// Single-head spatial self-attention with a residual: GN, 1x1 q/k/v, softmax over the H*W tokens of
/// q.k / sqrt(C), 1x1 proj_out. x [B, C, H, W] -> [B, C, H, W].
class AttnBlockImpl : public torch::nn::Module {
 public:
  AttnBlockImpl(int64_t channels, int64_t groups);
  torch::Tensor forward(const torch::Tensor& x);

 private:
  torch::nn::GroupNorm norm_{nullptr};
  torch::nn::Conv2d q_{nullptr};
  torch::nn::Conv2d k_{nullptr};
  torch::nn::Conv2d v_{nullptr};
  torch::nn::Conv2d proj_out_{nullptr};
};
TORCH_MODULE(AttnBlock);

/// Zero-pad one column on the right and one row at the bottom, then conv 3x3 stride 2 without
/// padding: [B, C, H, W] -> [B, C, ceil(H/2), ceil(W/2)] (H/2 x W/2 for even sizes).
class DownsampleImpl : public torch::nn::Module {
 public:
  explicit DownsampleImpl(int64_t channels);
  torch::Tensor forward(const torch::Tensor& x);

 private:
  torch::nn::Conv2d conv_{nullptr};
};
TORCH_MODULE(Downsample);

/// Nearest x2 (legacy nearest) then conv 3x3 pad 1: [B, C, H, W] -> [B, C, 2H, 2W].
class UpsampleImpl : public torch::nn::Module {
 public:
  explicit UpsampleImpl(int64_t channels);
  torch::Tensor forward(const torch::Tensor& x);

 private:
  torch::nn::Conv2d conv_{nullptr};
};
TORCH_MODULE(Upsample);

}  // namespace endoddc::diffusion
