// A training sample on a surface the renderer never made.
//
// The synthetic scenes draw their wall shape (flattening, collapse, bulges) from fixed training
// ranges, and a network that completes depth between samples learns those shapes as its prior: on
// the held-out wall shapes it is weakest at the sparse end (README "Sensors and densities"). More
// draws from the same ranges did not move that. A depth warp reshapes a rendered frame's surface
// after the fact: its depth is multiplied by a smooth gain field, a tilt plus a few Gaussian bulges
// and dents, before the sparse samples are drawn from it, so samples and ground truth agree on a
// shape the image's shading no longer shows. What the network is then taught is to follow the
// samples where they and the image disagree. Edges stay where they were (the gain is smooth), and
// invalid pixels (0) stay invalid. The image is not touched.
#pragma once

#include <vector>

#include <torch/torch.h>

#include "endoddc/data/random.h"

namespace endoddc::data {

/// One drawn reshaping. Coordinates: y in [-1, 1] over the frame's height, x over its width in
/// the same unit (so [-w/h, w/h]); a bump's centre is given in [-1, 1]^2 of the frame. The gain at
/// a pixel is exp(clamp(tilt_x x + tilt_y y + sum_k amplitude_k exp(-d_k^2 / (2 radius_k^2)),
/// -kMaxLogGain, kMaxLogGain)), d_k the distance to bump k's centre.
struct DepthWarp {
  struct Bump {
    double centre_x = 0.0;
    double centre_y = 0.0;
    double radius = 0.25;
    double amplitude = 0.0;  ///< log gain at the centre: > 0 a dent away from the camera, < 0 a bulge
  };
  std::vector<Bump> bumps;
  double tilt_x = 0.0;
  double tilt_y = 0.0;
};

/// The largest |log gain| warp_depth applies anywhere: depth changes by at most about 18 %.
inline constexpr double kMaxLogGain = 0.17;

/// Draws from fixed ranges (chosen a priori, not from any held-out setting): 1 to 6 bumps, centres
/// uniform over the frame, radius log-uniform in [0.1, 0.5] half-heights, amplitude uniform in
/// [-0.08, 0.08]; tilts uniform in [-0.05, 0.05].
DepthWarp draw_depth_warp(Rng& rng);

/// depth_mm [1,H,W] float (0 = no depth) -> the reshaped depth, same shape; 0 stays 0.
torch::Tensor warp_depth(const torch::Tensor& depth_mm, const DepthWarp& warp);

}  // namespace endoddc::data
