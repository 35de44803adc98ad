// The noise-prediction UNet of the diffusion refinement (`lrdm.Unet`, NETWORK.md §6.4).
#pragma once

#include <cstdint>
#include <vector>

#include <torch/torch.h>

#include "endoddc/diffusion/unet_blocks.h"
#include "endoddc/diffusion/diffusion_options.h"

namespace endoddc::diffusion {

/// `temb`: the two dense layers after the sinusoidal embedding (names temb.dense.{0,1}).
class TimestepEmbedderImpl : public torch::nn::Module {
 public:
  TimestepEmbedderImpl(int64_t channels, int64_t temb_channels);
  /// t [B] float -> [B, temb_channels] = dense1(swish(dense0(timestep_embedding(t, channels)))).
  torch::Tensor forward(const torch::Tensor& t);

 private:
  int64_t channels_;
  torch::nn::ModuleList dense_{nullptr};
};
TORCH_MODULE(TimestepEmbedder);

/// One resolution level of the UNet: `block` (ResnetBlocks), `attn` (AttnBlocks, empty where the level
/// has none) and, where present, `downsample` (down path) or `upsample` (up path).
class UnetLevelImpl : public torch::nn::Module {
 public:
  enum class Resample { kNone, kDown, kUp };
  /// Registers block, attn, then downsample/upsample (the reference's order). `attns` is empty or has
  /// one AttnBlock per ResnetBlock.
  UnetLevelImpl(std::vector<ResnetBlock> blocks, std::vector<AttnBlock> attns, Resample resample,
                int64_t resample_channels);

  size_t num_blocks() const { return blocks_.size(); }
  /// ResnetBlock i, then its AttnBlock if the level has attention.
  torch::Tensor block_forward(size_t i, const torch::Tensor& x, const torch::Tensor& temb);
  bool has_resample() const { return resample_ != Resample::kNone; }
  /// Downsample or Upsample; TORCH_CHECK that the level has one.
  torch::Tensor resample_forward(const torch::Tensor& x);

 private:
  std::vector<ResnetBlock> blocks_;
  std::vector<AttnBlock> attns_;
  Resample resample_;
  Downsample downsample_{nullptr};
  Upsample upsample_{nullptr};
};
TORCH_MODULE(UnetLevel);

/// The middle of the UNet: block_1, attn_1, block_2 at the lowest resolution.
class UnetMidImpl : public torch::nn::Module {
 public:
  UnetMidImpl(int64_t channels, int64_t temb_channels, int64_t groups, double dropout);
  torch::Tensor forward(const torch::Tensor& x, const torch::Tensor& temb);

 private:
  ResnetBlock block_1_{nullptr};
  AttnBlock attn_1_{nullptr};
  ResnetBlock block_2_{nullptr};
};
TORCH_MODULE(UnetMid);

/// ermongroup-DDIM UNet: conv_in, `levels = channel_mult.size()` down levels of num_res_blocks
/// ResnetBlocks (width channels * channel_mult[l]) with a stride-2 Downsample after every level but
/// the last, a mid block with attention, up levels of num_res_blocks + 1 blocks eating the LIFO skip
/// stack with a nearest-x2 Upsample before every level but the finest, GN, swish, conv_out.
/// Attention follows every res block at level `attention_level` (down and up path) when
/// 0 <= attention_level < levels, and always in the mid block. temb width = 4 * channels.
/// Registered names and order equal the reference's `lrdm.Unet.*` (temb, conv_in, down, mid, up,
/// norm_out, conv_out; `up.0` is the finest level).
/// Throws std::invalid_argument for empty channel_mult, non-positive sizes, or widths not divisible
/// by groups.
class DiffusionUnetImpl : public torch::nn::Module {
 public:
  explicit DiffusionUnetImpl(const diffusion::UnetOptions& options, int64_t in_channels = 2,
                             int64_t out_channels = 1);

  /// x [B, in_channels, H, W] (the reference feeds cat([condition, x_t], 1)), t [B] float timesteps
  /// (e.g. 950.0) -> predicted noise [B, out_channels, H, W], x's dtype and device.
  /// TORCH_CHECK: H and W multiples of size_multiple(), t of shape [B].
  torch::Tensor forward(const torch::Tensor& x, const torch::Tensor& t);

  /// 2^(levels - 1): H and W of the input must be multiples of it.
  int64_t size_multiple() const { return int64_t{1} << (levels_ - 1); }
  int64_t levels() const { return levels_; }
  int64_t in_channels() const { return in_channels_; }

 private:
  diffusion::UnetOptions options_;
  int64_t levels_;
  int64_t in_channels_;
  TimestepEmbedder temb_{nullptr};
  torch::nn::Conv2d conv_in_{nullptr};
  torch::nn::ModuleList down_{nullptr};
  UnetMid mid_{nullptr};
  torch::nn::ModuleList up_{nullptr};
  torch::nn::GroupNorm norm_out_{nullptr};
  torch::nn::Conv2d conv_out_{nullptr};
};
TORCH_MODULE(DiffusionUnet);

}  // namespace endoddc::diffusion
