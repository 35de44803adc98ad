// The depth the pipeline publishes, computed on a training batch, so that a loss can judge it.
//
// After the network the pipeline corrects the depth with the residuals at the samples and blends it
// toward their linear interpolation where they are dense (pipeline/sample_correction.h,
// pipeline/fine_detail.h). Those steps remove whatever the samples pin down (an offset or tilt the
// samples see; the surface between samples a few pixels apart), so a loss on the network's own
// depth spends capacity on errors nobody receives and weighs the detail between samples, which is
// what the network adds to the published depth, the same as that. These are the pipeline's own
// functions, run at the network's resolution (one network pixel per pixel) and differentiable in
// the depth (the masks, the triangulation and the outlier decisions are constants of the frame).
#pragma once

#include <torch/torch.h>

#include "endoddc/pipeline/fine_detail.h"
#include "endoddc/pipeline/sample_correction.h"

namespace endoddc::train {

/// depth_mm [B,1,H,W] float (the network's depth), sparse_mm [B,1,H,W] mm (0 = no sample), on one
/// device -> [B,1,H,W] float32 on the CPU: every frame with the sample correction and then the
/// fine detail applied as the pipeline applies them (every pixel valid; a step whose `enabled` is
/// false is skipped). Gradients flow to `depth_mm`.
torch::Tensor deployed_depth(const torch::Tensor& depth_mm, const torch::Tensor& sparse_mm,
                             const pipeline::SampleCorrectionOptions& correction = {},
                             const pipeline::FineDetailOptions& fine_detail = {});

/// L1 + L2 (masked means per sample, summed over the batch, as seq_l1_loss / seq_l2_loss with one
/// prediction) of deployed_depth(depth_mm, sparse_mm) against gt_mm [B,1,H,W]; 0-dim, on gt_mm's
/// device. With `relative_floor_mm` > 0 every frame's L1 is divided by the nearest fill's
/// (data::nearest_fill of its samples, on the same pixels), floored at `relative_floor_mm`, and its
/// L2 by the nearest fill's, floored at its square: each frame then counts by its gain over the
/// baseline, as the evaluation counts it, instead of by its error in mm, which a frame of 50
/// samples has ten times of one with 50000. 0 = in mm.
torch::Tensor deployed_depth_loss(const torch::Tensor& depth_mm, const torch::Tensor& sparse_mm,
                                  const torch::Tensor& gt_mm, double max_depth_mm,
                                  double relative_floor_mm = 0.0);

}  // namespace endoddc::train
