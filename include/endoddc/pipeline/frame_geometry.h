// The geometry between a camera frame and the network's input grid: one uniform scale, then a
// centred crop (or pad) to the network size, with the intrinsics kept consistent and the mapping
// back to the camera grid remembered.
//
// Pixel convention: data/intrinsics.h (pixel centres at integer coordinates). An input pixel centre
// (u, v) lands at network coordinates
//     u_n = (u + 0.5) * scale_x - 0.5 - offset_left,   v_n = (v + 0.5) * scale_y - 0.5 - offset_top,
// where scale_x = resized_width / input_width (likewise y) and the offsets place the network window
// in the resized image (negative offsets = padding). This is the mapping Intrinsics::resized and
// ::cropped apply to K, so to_network(K) projects a 3-D point to (u_n, v_n).
#pragma once

#include <cstdint>
#include <string>
#include <utility>

#include <torch/torch.h>

#include "endoddc/data/intrinsics.h"

namespace endoddc::pipeline {

enum class FitMode {
  kCrop,  ///< scale so the frame covers the network window, centre-crop the excess (no padding)
  kPad,   ///< scale so the whole frame fits, pad the rest (every input pixel has network support)
};

/// "crop" | "pad".
const char* to_string(FitMode mode);
/// Parses the names of to_string; throws std::invalid_argument otherwise.
FitMode parse_fit_mode(const std::string& name);

class FrameGeometry {
 public:
  /// Scale s = max (kCrop) or min (kPad) of network / input per axis; resized size round(input * s)
  /// (at least 1); offsets floor((resized - network) / 2), so an odd crop cuts its extra pixel at the
  /// bottom / right and an odd pad adds it at the top / left. Throws InputError for a non-positive
  /// size.
  FrameGeometry(int64_t input_height, int64_t input_width, int64_t network_height, int64_t network_width,
                FitMode mode);

  int64_t input_height() const { return input_height_; }
  int64_t input_width() const { return input_width_; }
  int64_t network_height() const { return network_height_; }
  int64_t network_width() const { return network_width_; }
  int64_t resized_height() const { return resized_height_; }
  int64_t resized_width() const { return resized_width_; }
  /// Top-left of the network window in the resized image (negative: padding on that side).
  int64_t offset_top() const { return offset_top_; }
  int64_t offset_left() const { return offset_left_; }
  double scale_x() const;
  double scale_y() const;
  /// True when the network grid equals the input grid (no resampling at all): every method below is
  /// then a no-op (the tensor methods return their argument, sparse_to_network only zeroes invalid
  /// values).
  bool identity() const;

  /// Network coordinates of an input pixel centre (formula above).
  std::pair<double, double> to_network(double u, double v) const;
  /// Input coordinates of a network pixel centre (the inverse).
  std::pair<double, double> to_input(double u_n, double v_n) const;
  /// The intrinsics of the network grid.
  data::Intrinsics to_network(const data::Intrinsics& K) const;

  /// RGB [3,H,W] float -> [3,h,w] float on the network grid: area-averaging (antialiased bilinear)
  /// when shrinking, bilinear when enlarging, then crop / zero-pad. Same device and dtype as `rgb`.
  /// Throws InputError unless `rgb` is floating point and [3, input_height, input_width].
  torch::Tensor rgb_to_network(const torch::Tensor& rgb) const;
  /// Sparse depth [1,H,W] float (mm, 0 = none) -> [1,h,w] on the network grid without interpolation:
  /// every valid sample goes to the network pixel nearest to its mapped centre (so it moves by at
  /// most half a network pixel); where several land on one pixel the nearest depth wins; samples
  /// mapped outside the window are dropped. Valid means > kValidDepthThresholdMm
  /// (common/depth_constants.h); a centre exactly between two pixels goes to the right / lower one.
  /// Deterministic on every device. Throws InputError unless floating point [1, input_height,
  /// input_width].
  torch::Tensor sparse_to_network(const torch::Tensor& sparse_depth_mm) const;
  /// [1,h,w] bool, CPU: network pixels whose centre lies on the resized image (false on padding).
  torch::Tensor network_support() const;

  struct InputDepth {
    torch::Tensor depth_mm;  ///< [1,H,W] float, 0 where invalid
    torch::Tensor valid;     ///< [1,H,W] bool: the input pixel centre maps onto supported network pixels
  };
  /// Dense network depth [1,h,w] -> the input grid, bilinear between network pixel centres; samples
  /// are clamped to the supported region so padding never mixes in; input pixels outside the network
  /// window (crop mode) are invalid; in pad mode every input pixel is valid. Throws InputError
  /// unless `network_depth_mm` is floating point and [1, network_height, network_width].
  InputDepth depth_to_input(const torch::Tensor& network_depth_mm) const;

 private:
  int64_t input_height_, input_width_, network_height_, network_width_;
  int64_t resized_height_ = 0, resized_width_ = 0;
  int64_t offset_top_ = 0, offset_left_ = 0;
};

}  // namespace endoddc::pipeline
