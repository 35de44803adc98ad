// Linear interpolation of scattered pixel samples over their Delaunay triangulation.
//
// Where samples are a few pixels apart, the barycentric blend of a triangle's three corners
// follows a smooth surface to second order, while nearest fill (data/baselines.h) is off by the
// slope times the distance to the nearest sample: on the synthetic tuning scenes it is a third
// closer to the truth at 5000 points. Outside the samples' convex hull there is no triangle; the
// caller decides what goes there (`covered` says where an interpolation exists); `extended`
// carries the samples past it by nearest fill.
//
// The triangulation depends on the sample positions only, so it is built once per frame and
// interpolates any number of value maps (the pipeline's sample correction and fine detail share
// one): each pixel keeps its triangle's three corners and barycentric weights.
#pragma once

#include <torch/torch.h>

namespace endoddc::data {

struct TriangulatedFill {
  torch::Tensor value;    ///< [1,H,W] float32: the interpolation, 0 where not covered
  torch::Tensor covered;  ///< [1,H,W] bool: inside a triangle (every sample is covered)
  /// [1,H,W] float32: the longest edge (px) of the triangle a pixel lies in, how finely the
  /// samples resolve the surface there; 0 at samples and where not covered.
  torch::Tensor edge_px;
  /// [1,H,W] float32: `value` inside the hull, the nearest sample's value outside it (0 everywhere
  /// without samples).
  torch::Tensor extended;
  /// [1,H,W] float32: the size (px) of the detail the samples resolve at each pixel: edge_px inside
  /// the hull, twice the distance to the nearest sample outside it (a pixel that far from every
  /// sample is as far from them as the middle of a triangle that size); 0 at samples, +inf
  /// without any.
  torch::Tensor resolution_px;
};

class SampleTriangulation {
 public:
  /// samples [1,H,W] bool, any device: the pixels whose values will be known (triangulated on the
  /// CPU by data/delaunay.h). Fewer than three samples, or all on one line: only the samples are covered.
  explicit SampleTriangulation(const torch::Tensor& samples);

  /// values [1,H,W] float (read at the samples only) -> the interpolation, on the CPU.
  TriangulatedFill interpolate(const torch::Tensor& values) const;
  const torch::Tensor& samples() const { return samples_; }

 private:
  void locate_nearest_samples();  // nearest_ and resolution_px_, after the triangles

  torch::Tensor samples_;  // [1,H,W] bool CPU
  torch::Tensor corners_;  // [3,H*W] int64: flat pixel index of each corner (the pixel itself at samples)
  torch::Tensor weights_;  // [3,H*W] float32: barycentric weights (0 where not covered)
  torch::Tensor covered_;  // [1,H,W] bool
  torch::Tensor edge_px_;  // [1,H,W] float32
  torch::Tensor nearest_;        // [H*W] int64: flat pixel index of the nearest sample (itself without samples)
  torch::Tensor resolution_px_;  // [1,H,W] float32
  bool has_samples_ = false;
};

/// SampleTriangulation(samples).interpolate(values), on the values' device.
TriangulatedFill triangulated_fill(const torch::Tensor& values, const torch::Tensor& samples);

/// sparse depth [1,H,W] mm (0 = missing) -> dense [1,H,W] float32 on its device: the samples'
/// triangulated_fill inside their convex hull, nearest fill outside it; all zero without samples.
torch::Tensor linear_fill(const torch::Tensor& sparse_depth_mm);

}  // namespace endoddc::data
