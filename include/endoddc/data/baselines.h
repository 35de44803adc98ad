// Classical depth-completion baselines, reported by the evaluator beside the network.
//
// Both take sparse depth [1,H,W] float (mm, 0 = missing; any device, computed on the CPU with
// OpenCV) and return dense depth [1,H,W] float32 mm on the same device. With at least one
// measurement every output pixel is finite and positive; with none the output is all zero.
#pragma once

#include <cstdint>

#include <torch/torch.h>

namespace endoddc::data {

/// Every pixel takes the value of the nearest measured pixel (Voronoi fill; Euclidean distance
/// from OpenCV's 5x5-mask distance transform, exact at the measurements).
torch::Tensor nearest_fill(const torch::Tensor& sparse_depth_mm);

/// IP-Basic (Ku, Harakeh, Waslander, "In Defense of Classical Image Processing: Fast Depth
/// Completion on the CPU", CRV 2018), its fast variant: invert (d' = max_depth - d, so dilation
/// favours near surfaces), dilate with a diamond kernel, close holes (5x5), fill the remaining
/// empty pixels from a 7x7 dilation, then repeat a large (31x31) dilation fill until no pixel is
/// empty (IP-Basic's "large fill"; an endoscope image has no sky to extrapolate), median blur (5),
/// bilateral or Gaussian blur (5), invert back.
struct IpBasicOptions {
  double max_depth_mm = 110.0;  ///< inversion depth; must exceed every input depth
  /// Diamond kernel size (odd); 0 = adapt to the density: radius = the mean spacing of the
  /// measurements sqrt(H*W / count), so neighbouring diamonds meet (size >= 5; IP-Basic's fixed 5
  /// suits LiDAR rows; 500 endoscope points are ~13 px apart at 256x320, giving size 25).
  int64_t diamond_kernel = 0;
  enum class Blur { kBilateral, kGaussian, kNone };
  Blur blur = Blur::kBilateral;
  double bilateral_sigma_color = 1.5;  ///< mm (IP-Basic's 1.5 m in KITTI's metres; ranges match)
  double bilateral_sigma_space = 2.0;  ///< pixels
};
torch::Tensor ip_basic_fill(const torch::Tensor& sparse_depth_mm, const IpBasicOptions& options = {});

/// The default options with the inversion depth raised above the deepest of these samples
/// (max(110 mm, 1.1 x the deepest + 1 mm)): StereoMIS depth reaches 250 mm, and outliers twice the
/// depth, beyond the C3VD-sized default.
IpBasicOptions ip_basic_options_for(const torch::Tensor& sparse_depth_mm);

}  // namespace endoddc::data
