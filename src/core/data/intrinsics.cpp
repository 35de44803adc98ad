#include "endoddc/data/intrinsics.h"

namespace endoddc::data {

Intrinsics Intrinsics::resized(int64_t width, int64_t height, int64_t new_width,
                               int64_t new_height) const {
  const double sx = static_cast<double>(new_width) / static_cast<double>(width);
  const double sy = static_cast<double>(new_height) / static_cast<double>(height);
  return {fx * sx, fy * sy, (cx + 0.5) * sx - 0.5, (cy + 0.5) * sy - 0.5};
}

Intrinsics Intrinsics::cropped(int64_t left, int64_t top) const {
  return {fx, fy, cx - static_cast<double>(left), cy - static_cast<double>(top)};
}

Intrinsics CameraPreset::at_size(int64_t new_width, int64_t new_height) const {
  return K.resized(width, height, new_width, new_height);
}

const CameraPreset& c3vd_camera() {
  static const CameraPreset preset{"c3vd", {802.319, 801.885, 668.286, 547.733}, 1350, 1080};
  return preset;
}

const CameraPreset& stereomis_p1_camera() {
  static const CameraPreset preset{"stereomis_p1", {1039.627, 1039.412, 596.543, 502.235}, 1280, 1024};
  return preset;
}

const CameraPreset& stereomis_camera() {
  static const CameraPreset preset{"stereomis", {1033.894, 1033.714, 604.578, 514.976}, 1280, 1024};
  return preset;
}

}  // namespace endoddc::data
