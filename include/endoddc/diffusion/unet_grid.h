// Where the diffusion UNet runs: the map between the native 1/4-resolution grid and the UNet grid
// (NETWORK.md §9.2).
#pragma once

#include <cstdint>

#include <torch/torch.h>

#include "endoddc/diffusion/diffusion_options.h"

namespace endoddc::diffusion {

/// DiffusionGrid::kOfficial: legacy-nearest resize to a fixed grid and back (the reference; source
/// index = floor(dst_index * src_size / dst_size) both ways, so the round trip is not an identity).
/// DiffusionGrid::kNative: replicate-pad on the right/bottom to the next multiple of `multiple`, crop
/// back.
class UnetGrid {
 public:
  /// native_height/width: the map size (h x w); multiple: 2^(levels-1) of the UNet;
  /// official_height/width: the fixed grid (must be multiples of `multiple`).
  /// Throws std::invalid_argument for non-positive sizes or an official grid off the multiple.
  UnetGrid(diffusion::DiffusionGrid policy, int64_t native_height, int64_t native_width, int64_t multiple,
           int64_t official_height, int64_t official_width);

  diffusion::DiffusionGrid policy() const { return policy_; }
  int64_t native_height() const { return native_height_; }
  int64_t native_width() const { return native_width_; }
  /// Size of the grid the UNet runs on.
  int64_t height() const { return height_; }
  int64_t width() const { return width_; }

  /// [B, C, h, w] -> [B, C, height(), width()] (nearest resize or replicate pad). TORCH_CHECK on size.
  torch::Tensor to_grid(const torch::Tensor& native) const;
  /// [B, C, height(), width()] -> [B, C, h, w] (nearest resize or crop). TORCH_CHECK on size.
  torch::Tensor to_native(const torch::Tensor& grid) const;

 private:
  diffusion::DiffusionGrid policy_;
  int64_t native_height_;
  int64_t native_width_;
  int64_t height_;
  int64_t width_;
};

}  // namespace endoddc::diffusion
