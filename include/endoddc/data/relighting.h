// A training sample seen under light the renderer never made.
//
// The synthetic scenes randomize the light guides, the exposure, the tissue colour and the display
// gamma, but only inside their ranges; a network that reads distance from shading learns those
// ranges, and the held-out scene families (README "Sensors and densities") show it failing just
// outside them. Relighting changes the photometry of a rendered frame after the fact: a global
// exposure gain, a display gamma, per-channel gains (tissue colour) and a smooth spatial gain field
// (a light guide moved or tilted: a tilt across the frame plus a radial term round a drawn centre).
// Edges, texture and geometry stay where they were, so what the network can still use is the
// image's structure, not its absolute brightness. The sparse depth is not touched.
#pragma once

#include <array>

#include <torch/torch.h>

#include "endoddc/data/random.h"

namespace endoddc::data {

/// One drawn change of light. Coordinates are normalised to [-1, 1] across the frame's width and
/// height; the gain at a pixel is exposure * channel[c] * exp(tilt_x x + tilt_y y + curvature r^2),
/// r the distance to (centre_x, centre_y), applied to rgb^gamma.
struct Relighting {
  double exposure = 1.0;
  double gamma = 1.0;
  std::array<double, 3> channel{1.0, 1.0, 1.0};
  double tilt_x = 0.0;
  double tilt_y = 0.0;
  double curvature = 0.0;
  double centre_x = 0.0;
  double centre_y = 0.0;
};

/// Draws from fixed ranges chosen to reach beyond the renderer's own (README "Sensors and
/// densities", "Relit samples"): exposure log-uniform in [0.5, 2], gamma log-uniform in [0.7, 1.4], each
/// channel in [0.85, 1.15], tilts in [-0.5, 0.5], curvature in [-0.5, 0.2], centre in [-0.7, 0.7]^2.
Relighting draw_relighting(Rng& rng);

/// rgb [3,H,W] float in [0,1] -> the relit image, same shape, clamped to [0,1].
torch::Tensor relight(const torch::Tensor& rgb, const Relighting& light);

}  // namespace endoddc::data
