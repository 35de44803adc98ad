// Depth detail finer than the network's pixel, from the samples at the camera's resolution.
//
// The network's depth reaches the camera grid by bilinear upsampling, so where the samples are
// denser than the network's pixels their structure between network pixel centres is lost (each
// network pixel keeps one of the samples it covers). Nearest fill of the same samples at the two
// resolutions differs by exactly that structure:
//   detail = nearest_fill(samples on the camera grid) - up(nearest_fill(samples on the network grid)).
// This step adds it to the network's upsampled depth, weighted by how much the camera grid's
// nearest fill knows about a pixel: w = exp(-(d / p)^2 / 2), d the distance to the nearest sample
// and p the size of a network pixel, both in camera pixels. Where samples are sparse (d >> p)
// nothing changes; where every network pixel covers a few of them the output carries their
// detail. For a model with a nearest pre-fill (ModelOptions::prefill) the sum is its residual
// over the pre-fill taken at the camera's resolution, up(network - prefill) + prefill at w = 1.
// On the host (CPU tensors), before the sample correction.
#pragma once

#include <torch/torch.h>

#include "endoddc/pipeline/frame_geometry.h"

namespace endoddc::pipeline {

struct FineDetailOptions {
  bool enabled = true;
  /// p = scale x the network pixel size; > 0. 0.5 (the weight 0.61 one camera pixel from a sample
  /// when the network runs at half the camera's size) was chosen on a tuning split of its own,
  /// against 1.0, which also added the samples' Voronoi edges at a few thousand points.
  double scale = 0.5;

  /// Throws io::ConfigError naming the field.
  void validate() const;
};

template <typename V>
void visit(V& v, FineDetailOptions& o) {
  v.field("enabled", o.enabled);
  v.field("scale", o.scale);
}

/// depth_mm [1,H,W] float (the network's depth on the input grid) and valid [1,H,W] bool;
/// sparse_mm [1,H,W] float mm, the samples the network got (0 = none); network_sparse_mm [1,h,w],
/// the same samples on the network grid (FrameGeometry::sparse_to_network). Returns the depth
/// with the detail added where valid (unchanged elsewhere, and without samples).
torch::Tensor add_fine_detail(const torch::Tensor& depth_mm, const torch::Tensor& valid, const torch::Tensor& sparse_mm,
                              const torch::Tensor& network_sparse_mm, const FrameGeometry& geometry,
                              const FineDetailOptions& options);

}  // namespace endoddc::pipeline
