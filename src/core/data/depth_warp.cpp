#include "endoddc/data/depth_warp.h"

namespace endoddc::data {

DepthWarp draw_depth_warp(Rng& rng) {
  DepthWarp warp;
  const auto count = 1 + rng.below(6);
  for (uint64_t k = 0; k < count; ++k) {
    DepthWarp::Bump b;
    b.centre_x = rng.uniform(-1.0, 1.0);
    b.centre_y = rng.uniform(-1.0, 1.0);
    b.radius = rng.log_uniform(0.1, 0.5);
    b.amplitude = rng.uniform(-0.08, 0.08);
    warp.bumps.push_back(b);
  }
  warp.tilt_x = rng.uniform(-0.05, 0.05);
  warp.tilt_y = rng.uniform(-0.05, 0.05);
  return warp;
}

torch::Tensor warp_depth(const torch::Tensor& depth_mm, const DepthWarp& warp) {
  TORCH_CHECK(depth_mm.dim() == 3 && depth_mm.size(0) == 1, "warp_depth: depth must be [1,H,W]");
  const auto opts = depth_mm.options().dtype(torch::kFloat);
  const int64_t h = depth_mm.size(1), w = depth_mm.size(2);
  const double aspect = static_cast<double>(w) / static_cast<double>(h);
  const auto y = torch::linspace(-1.0, 1.0, h, opts).view({h, 1});
  const auto x = torch::linspace(-aspect, aspect, w, opts).view({1, w});
  auto log_gain = warp.tilt_x * x + warp.tilt_y * y;  // [h,w]
  for (const auto& b : warp.bumps) {
    const auto d2 = (x - b.centre_x * aspect).square() + (y - b.centre_y).square();
    log_gain = log_gain + b.amplitude * torch::exp(-d2 / (2.0 * b.radius * b.radius));
  }
  // The gain is positive everywhere, so a pixel without depth (0) stays without.
  return (depth_mm.to(torch::kFloat) * torch::exp(log_gain.clamp(-kMaxLogGain, kMaxLogGain))).contiguous();
}

}  // namespace endoddc::data
