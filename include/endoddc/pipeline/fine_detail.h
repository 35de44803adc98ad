// Depth detail finer than the network's pixel, from the samples at the camera's resolution.
//
// The network sees the frame at its own (smaller) size and, where samples are dense, its depth
// between them is no better than what the samples themselves say: on the tuning split its error
// at a few thousand points stayed above the samples' linear interpolation however it was
// corrected. Where the samples resolve the surface finer than the network can, their own
// interpolation is the better estimate. This step, the last of the post-processing, blends the
// depth toward the linear interpolation over the samples' Delaunay triangles
// (data/triangulated_fill.h), per pixel by how fine its triangle is:
//   w = 1 / (1 + (L / (scale * p))^4),
// L the longest edge of the triangle the pixel lies in and p the size of a network pixel, both in
// camera pixels. Small triangles (dense samples) take the interpolation, large ones (sparse
// samples, holes in a stereo match) keep the network's depth. Past the samples' convex hull the
// target is the nearest sample and L twice the distance to it (`beyond_hull`; on the tuning
// split a grid of 50000 points short of the frame's border lost 67 % to nearest fill in RMSE on
// the held-out family instead of 76 %, and no cell fell by more than 0.4 points), with a
// crossover of its own (`beyond_hull_scale`). On the host (CPU tensors).
#pragma once

#include <torch/torch.h>

#include "endoddc/data/triangulated_fill.h"

namespace endoddc::pipeline {

struct FineDetailOptions {
  bool enabled = true;
  /// The triangle size, in network pixels, at which the interpolation and the network weigh the
  /// same; > 0. 6 was chosen on a tuning split of its own (README "Sensors and densities"): 4
  /// gave up MAE at a few thousand points, 6 lost no cell that 4 won.
  double scale = 6.0;
  /// Past the samples' convex hull too, toward the nearest sample, with twice the distance to it
  /// as the triangle size (data::TriangulatedFill::resolution_px).
  bool beyond_hull = true;
  /// The crossover past the hull, in network pixels; > 0. There the network extrapolates with no
  /// sample on one side, and on scenes unlike its training data that extrapolation fails first:
  /// on the tuning split a grid of 50000 points, whose field of view leaves a tenth of the frame
  /// on each side without samples, lost 13 % to nearest fill in RMSE on the held-out family with
  /// 6 and won 8 % with 20, which cost the familiar scenes' grids up to 17 points and no other
  /// pattern anything (README "Sensors and densities"). The border samples are carried further
  /// than a triangle's corners are: a model that is right on unfamiliar scenes before it is best
  /// on familiar ones.
  double beyond_hull_scale = 20.0;

  /// Throws io::ConfigError naming the field.
  void validate() const;
};

template <typename V>
void visit(V& v, FineDetailOptions& o) {
  v.field("enabled", o.enabled);
  v.field("scale", o.scale);
  v.field("beyond_hull", o.beyond_hull);
  v.field("beyond_hull_scale", o.beyond_hull_scale);
}

/// depth_mm [1,H,W] float (mm, on the camera grid) and valid [1,H,W] bool; sparse_mm [1,H,W]
/// float mm, the samples' values, and `triangulation` the triangulation of the samples to trust
/// (the pipeline's: every measured valid pixel); network_pixel_px: the size of a network pixel in
/// pixels of this grid. Returns the blended depth where valid (unchanged elsewhere, and with
/// fewer than three samples).
torch::Tensor add_fine_detail(const torch::Tensor& depth_mm, const torch::Tensor& valid, const torch::Tensor& sparse_mm,
                              const data::SampleTriangulation& triangulation, double network_pixel_px,
                              const FineDetailOptions& options);

}  // namespace endoddc::pipeline
