// Pinhole intrinsics and the camera presets of the supported datasets.
//
// Pixel convention (used by every function of endoddc::data): pixel (row v, column u) covers
// [u - 0.5, u + 0.5] x [v - 0.5, v + 0.5]; its centre is at the integer coordinates (u, v). A camera
// point (x, y, z) with z > 0 (x right, y down, z forward, mm) projects to
// u = fx * x / z + cx, v = fy * y / z + cy.
#pragma once

#include <array>
#include <cstdint>
#include <string>

namespace endoddc::data {

struct Intrinsics {
  double fx = 0.0;  ///< focal length, pixels
  double fy = 0.0;
  double cx = 0.0;  ///< principal point, pixels (pixel-centre convention above)
  double cy = 0.0;

  /// The intrinsics after resizing a width x height image to new_width x new_height (pixel areas
  /// scaled, as cv::resize and PIL do): f' = f * s, c' = (c + 0.5) * s - 0.5, per axis.
  Intrinsics resized(int64_t width, int64_t height, int64_t new_width, int64_t new_height) const;
  /// The intrinsics after cropping with the window's top-left pixel at (left, top).
  Intrinsics cropped(int64_t left, int64_t top) const;
  std::array<double, 4> as_array() const { return {fx, fy, cx, cy}; }
  bool operator==(const Intrinsics& o) const {
    return fx == o.fx && fy == o.fy && cx == o.cx && cy == o.cy;
  }
};

/// Intrinsics at a camera's native resolution.
struct CameraPreset {
  std::string name;
  Intrinsics K;
  int64_t width = 0;
  int64_t height = 0;

  /// K for an image of this camera resized to width x height (Intrinsics::resized).
  Intrinsics at_size(int64_t new_width, int64_t new_height) const;
};

/// C3VD (NETWORK.md §12.3): 1350 x 1080, fx 802.319, fy 801.885, cx 668.286, cy 547.733.
const CameraPreset& c3vd_camera();
/// StereoMIS sequences whose path contains "P1": 1280 x 1024, 1039.627, 1039.412, 596.543, 502.235.
const CameraPreset& stereomis_p1_camera();
/// Other StereoMIS sequences: 1280 x 1024, 1033.894, 1033.714, 604.578, 514.976.
const CameraPreset& stereomis_camera();

}  // namespace endoddc::data
