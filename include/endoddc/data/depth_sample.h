// The unit of data every endoddc component exchanges: one RGB frame, its sparse depth, its ground
// truth and its intrinsics.
#pragma once

#include <string>
#include <vector>

#include <torch/torch.h>

#include "endoddc/data/intrinsics.h"

namespace endoddc::data {

/// One frame. All tensors are CPU, contiguous, on the same H x W grid, and K refers to that grid.
struct DepthSample {
  torch::Tensor rgb;              ///< [3,H,W] float32 in [0,1], RGB order, not normalised
  torch::Tensor sparse_depth_mm;  ///< [1,H,W] float32 mm, 0 = no measurement
  torch::Tensor gt_depth_mm;      ///< [1,H,W] float32 mm, 0 = invalid
  Intrinsics K;                   ///< fx, fy, cx, cy in pixels of this grid
  std::string id;                 ///< where the frame came from (file path or scene/frame)
};

/// A batch stacked from samples of equal size.
struct DepthBatch {
  torch::Tensor rgb;              ///< [B,3,H,W] float32 in [0,1]
  torch::Tensor sparse_depth_mm;  ///< [B,1,H,W] float32 mm, 0 = missing
  torch::Tensor gt_depth_mm;      ///< [B,1,H,W] float32 mm, 0 = invalid
  torch::Tensor intrinsics;       ///< [B,4] float32 (fx, fy, cx, cy)
  std::vector<std::string> ids;
};

/// Checks the DepthSample contract (shapes, dtypes, equal sizes); throws c10::Error otherwise.
void check_sample(const DepthSample& sample);

/// Stacks samples of equal size into a batch; throws c10::Error on an empty list or a size mismatch.
DepthBatch collate(const std::vector<DepthSample>& samples);

/// ImageNet normalisation, (rgb - mean) / std with mean (0.485, 0.456, 0.406) and std
/// (0.229, 0.224, 0.225). rgb: [3,H,W] or [B,3,H,W] float in [0,1], any device; returns the same
/// shape, dtype and device. The datasets never apply it; the pipeline does.
torch::Tensor imagenet_normalize(const torch::Tensor& rgb);

}  // namespace endoddc::data
