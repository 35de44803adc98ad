#include "endoddc/diffusion/unet_blocks.h"

#include <cmath>

#include "endoddc/common/autocast_state.h"

namespace endoddc::diffusion {
namespace {

namespace F = torch::nn::functional;

torch::nn::GroupNorm group_norm(int64_t groups, int64_t channels) {
  return torch::nn::GroupNorm(
      torch::nn::GroupNormOptions(groups, channels).eps(kUnetGroupNormEps).affine(true));
}

torch::nn::Conv2d conv(int64_t in, int64_t out, int64_t kernel, int64_t stride, int64_t padding) {
  return torch::nn::Conv2d(
      torch::nn::Conv2dOptions(in, out, kernel).stride(stride).padding(padding).bias(true));
}

}  // namespace

torch::Tensor swish(const torch::Tensor& x) { return x * torch::sigmoid(x); }

torch::Tensor timestep_embedding(const torch::Tensor& t, int64_t dim) {
  TORCH_CHECK(t.dim() == 1, "timestep_embedding: timesteps must be 1-D [B], got ", t.sizes());
  TORCH_CHECK(t.is_floating_point(), "timestep_embedding: float timesteps expected, got ", t.scalar_type());
  TORCH_CHECK(dim >= 4, "timestep_embedding: dim must be >= 4, got ", dim);
  const int64_t half = dim / 2;
  const Fp32Region fp32;
  // Reduced precision is widened (float64 stays): bf16 cannot even represent t = 950.
  const auto t_fp32 = t.scalar_type() == torch::kDouble ? t : t.to(torch::kFloat);  // [B]
  // Same operation order as the reference (arange * -scale, exp, outer product) for float32 parity.
  const double scale = std::log(10000.0) / static_cast<double>(half - 1);
  const auto frequencies = torch::exp(torch::arange(half, t_fp32.options()) * -scale);  // [half]
  const auto angles = t_fp32.unsqueeze(1) * frequencies.unsqueeze(0);                   // [B, half]
  auto embedding = torch::cat({torch::sin(angles), torch::cos(angles)}, 1);       // [B, 2*half]
  if (dim % 2 == 1) embedding = F::pad(embedding, F::PadFuncOptions({0, 1, 0, 0}));
  return embedding;
}

ResnetBlockImpl::ResnetBlockImpl(int64_t in_channels, int64_t out_channels, int64_t temb_channels,
                                 int64_t groups, double dropout) {
  norm1_ = register_module("norm1", group_norm(groups, in_channels));
  conv1_ = register_module("conv1", conv(in_channels, out_channels, 3, 1, 1));
  temb_proj_ = register_module("temb_proj", torch::nn::Linear(temb_channels, out_channels));
  norm2_ = register_module("norm2", group_norm(groups, out_channels));
  dropout_ = register_module("dropout", torch::nn::Dropout(dropout));
  conv2_ = register_module("conv2", conv(out_channels, out_channels, 3, 1, 1));
  if (in_channels != out_channels) {
    nin_shortcut_ = register_module("nin_shortcut", conv(in_channels, out_channels, 1, 1, 0));
  }
}

torch::Tensor ResnetBlockImpl::forward(const torch::Tensor& x, const torch::Tensor& temb) {
  auto h = conv1_(swish(forward_in_weight_dtype(norm1_, x)));
  h = h + temb_proj_(swish(temb)).unsqueeze(-1).unsqueeze(-1);
  h = conv2_(dropout_(swish(forward_in_weight_dtype(norm2_, h))));
  const auto shortcut = nin_shortcut_ ? nin_shortcut_(x) : x;
  return shortcut + h;
}

AttnBlockImpl::AttnBlockImpl(int64_t channels, int64_t groups) {
  norm_ = register_module("norm", group_norm(groups, channels));
  q_ = register_module("q", conv(channels, channels, 1, 1, 0));
  k_ = register_module("k", conv(channels, channels, 1, 1, 0));
  v_ = register_module("v", conv(channels, channels, 1, 1, 0));
  proj_out_ = register_module("proj_out", conv(channels, channels, 1, 1, 0));
}

torch::Tensor AttnBlockImpl::forward(const torch::Tensor& x) {
  const auto normed = forward_in_weight_dtype(norm_, x);
  const int64_t b = x.size(0), c = x.size(1), h = x.size(2), w = x.size(3);
  const auto q = q_(normed).reshape({b, c, h * w}).permute({0, 2, 1});  // [B, N, C]
  const auto k = k_(normed).reshape({b, c, h * w});                     // [B, C, N]
  const auto v = v_(normed).reshape({b, c, h * w});                     // [B, C, N]
  auto weights = torch::bmm(q, k) * std::pow(static_cast<double>(c), -0.5);  // [B, N(query), N(key)]
  weights = softmax_fp32(weights, 2);
  const auto attended = torch::bmm(v, weights.to(v.scalar_type()).permute({0, 2, 1})).reshape({b, c, h, w});
  return x + proj_out_(attended);
}

DownsampleImpl::DownsampleImpl(int64_t channels) {
  conv_ = register_module("conv", conv(channels, channels, 3, 2, 0));
}

torch::Tensor DownsampleImpl::forward(const torch::Tensor& x) {
  return conv_(F::pad(x, F::PadFuncOptions({0, 1, 0, 1}).mode(torch::kConstant).value(0)));
}

UpsampleImpl::UpsampleImpl(int64_t channels) {
  conv_ = register_module("conv", conv(channels, channels, 3, 1, 1));
}

torch::Tensor UpsampleImpl::forward(const torch::Tensor& x) {
  const auto up = F::interpolate(
      x, F::InterpolateFuncOptions().scale_factor(std::vector<double>{2.0, 2.0}).mode(torch::kNearest));
  return conv_(up);
}

}  // namespace endoddc::diffusion
