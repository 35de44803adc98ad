// Geometric and photometric transforms of a DepthSample that keep RGB, depth and intrinsics
// consistent: after any of them, a camera point P of the original scene appears, in both the RGB
// and the depth maps, at the pixel where the new K projects the transformed point P' (given per
// function), and the depth there is P'.z.
//
// Every function takes and returns the DepthSample contract (depth_sample.h): CPU float tensors,
// rgb [3,H,W] in [0,1], depth maps [1,H,W] in mm with 0 = invalid. Sparse depth is always moved
// with nearest-neighbour sampling (measurements are never blended); an undefined sparse map stays
// undefined. Tensor contract violations throw c10::Error.
#pragma once

#include <array>
#include <cstdint>

#include "endoddc/data/depth_sample.h"
#include "endoddc/data/random.h"

namespace endoddc::data {

/// How ground-truth depth is resampled when the grid changes size.
enum class DepthInterpolation {
  kNearest,      ///< nearest pixel centre: values stay exact GT values, validity is kept
  kLinear,       ///< bilinear (area average when shrinking) over all pixels: blends invalid
                 ///< zeros into valid edges, as the reference's PIL resize does
  kLinearValid,  ///< bilinear over valid pixels only (weights renormalised); invalid where no
                 ///< valid pixel contributes
};

/// Resizes to height x width. RGB: bilinear, area average when shrinking. P' = P.
/// K: Intrinsics::resized.
DepthSample resize(const DepthSample& sample, int64_t height, int64_t width,
                   DepthInterpolation depth = DepthInterpolation::kNearest);

/// Resizes so that the shorter side becomes `short_side`, the other int(short_side * long / short)
/// (torchvision Resize(int)).
DepthSample resize_short_side(const DepthSample& sample, int64_t short_side,
                              DepthInterpolation depth = DepthInterpolation::kNearest);

/// The window of height x width whose top-left pixel is (top, left) in the input; parts outside
/// the input are zero (black RGB, invalid depth). P' = P. K: cx - left, cy - top.
DepthSample crop(const DepthSample& sample, int64_t top, int64_t left, int64_t height,
                 int64_t width);

/// Centre crop as torchvision's CenterCrop: zero-pads when the crop is larger than the image.
DepthSample center_crop(const DepthSample& sample, int64_t height, int64_t width);

/// Horizontal flip (mirror image): P' = (-x, y, z); K: cx' = W - 1 - cx.
DepthSample hflip(const DepthSample& sample);

/// Rotates the image by angle_deg counter-clockwise on screen about the principal point, i.e.
/// rolls the camera about its optical axis: P' = Rz P with Rz = [[c, s, 0], [-s, c, 0], [0, 0, 1]],
/// c = cos(angle), s = sin(angle); K unchanged, exact also for fx != fy (the warp is K Rz K^-1).
/// Uncovered pixels are zero. Nearest sampling for all maps by default (the reference rotates with
/// nearest interpolation); linear_rgb = true samples RGB bilinearly.
DepthSample rotate(const DepthSample& sample, double angle_deg, bool linear_rgb = false);

/// Divides all depth by s (the scene shrinks by s about the camera centre): P' = P / s. Pixels
/// and K do not change.
DepthSample scale_depth(const DepthSample& sample, double s);

/// Zoom by s (the reference's scale augmentation): resize to round(H*s) x round(W*s), then
/// scale_depth(s). P' = P / s; K as for resize.
DepthSample scale(const DepthSample& sample, double s,
                  DepthInterpolation depth = DepthInterpolation::kNearest);

/// Colour jitter factors (torchvision ColorJitter without hue), applied in `order`
/// (0 brightness, 1 contrast, 2 saturation), clamping to [0,1] after each step.
struct ColorJitter {
  double brightness = 1.0;  ///< rgb * f
  double contrast = 1.0;    ///< blend with the mean grey level: mean + f * (rgb - mean)
  double saturation = 1.0;  ///< blend with the grey image: grey + f * (rgb - grey)
  std::array<int, 3> order{0, 1, 2};
};

/// Photometric only: depth, sparse depth and K unchanged.
DepthSample color_jitter(const DepthSample& sample, const ColorJitter& jitter);

/// A transform applied by a dataset to every raw frame (before sparse sampling).
class FrameTransform {
 public:
  virtual ~FrameTransform() = default;
  /// Must be thread-safe (const) and draw all randomness from rng.
  virtual DepthSample apply(const DepthSample& sample, Rng& rng) const = 0;
};

/// The reference's evaluation preprocessing (NETWORK.md §12.2): resize the short side, then
/// centre-crop (zero-padding if narrower). Sizes are parameters; the defaults are the reference's.
struct EvalPreprocessOptions {
  int64_t short_side = 240;
  int64_t crop_height = 228;
  int64_t crop_width = 304;
  DepthInterpolation depth = DepthInterpolation::kNearest;
};

class EvalPreprocess : public FrameTransform {
 public:
  explicit EvalPreprocess(EvalPreprocessOptions options = {});
  DepthSample apply(const DepthSample& sample, Rng& rng) const override;

 private:
  EvalPreprocessOptions options_;
};

/// The reference's training augmentation (NETWORK.md §11.6), in its order: horizontal flip,
/// rotation, zoom (short side to int(short_side * s), depth / s), colour jitter, centre crop.
struct TrainAugmentationOptions {
  double hflip_probability = 0.5;
  double max_rotation_deg = 5.0;   ///< angle ~ U(-max, max)
  double min_scale = 1.0;          ///< s ~ U(min_scale, max_scale)
  double max_scale = 1.5;
  double brightness = 0.4;         ///< factor ~ U(1 - b, 1 + b)
  double contrast = 0.4;
  double saturation = 0.4;
  int64_t short_side = 240;
  int64_t crop_height = 228;
  int64_t crop_width = 304;
  DepthInterpolation depth = DepthInterpolation::kNearest;
};

/// The random choices of one augmentation.
struct AugmentationDraw {
  bool flip = false;
  double angle_deg = 0.0;
  double scale = 1.0;
  ColorJitter jitter;
};

class TrainAugmentation : public FrameTransform {
 public:
  explicit TrainAugmentation(TrainAugmentationOptions options = {});
  AugmentationDraw draw(Rng& rng) const;
  DepthSample apply(const DepthSample& sample, const AugmentationDraw& draw) const;
  DepthSample apply(const DepthSample& sample, Rng& rng) const override;

 private:
  TrainAugmentationOptions options_;
};

}  // namespace endoddc::data
