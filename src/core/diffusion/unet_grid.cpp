#include "endoddc/diffusion/unet_grid.h"

#include <stdexcept>
#include <string>
#include <vector>

namespace endoddc::diffusion {
namespace {

namespace F = torch::nn::functional;

int64_t round_up(int64_t value, int64_t multiple) { return (value + multiple - 1) / multiple * multiple; }

torch::Tensor nearest_resize(const torch::Tensor& x, int64_t height, int64_t width) {
  if (x.size(2) == height && x.size(3) == width) return x;
  // Legacy nearest (not nearest-exact): what the reference's F.interpolate(mode="nearest") does.
  return F::interpolate(
      x, F::InterpolateFuncOptions().size(std::vector<int64_t>{height, width}).mode(torch::kNearest));
}

void check_map(const torch::Tensor& x, int64_t height, int64_t width, const char* what) {
  TORCH_CHECK(x.dim() == 4 && x.size(2) == height && x.size(3) == width, "UnetGrid::", what,
              ": expected a [B, C, ", height, ", ", width, "] map, got ", x.sizes());
}

}  // namespace

UnetGrid::UnetGrid(diffusion::DiffusionGrid policy, int64_t native_height, int64_t native_width, int64_t multiple,
                   int64_t official_height, int64_t official_width)
    : policy_(policy), native_height_(native_height), native_width_(native_width) {
  if (native_height < 1 || native_width < 1 || multiple < 1) {
    throw std::invalid_argument("UnetGrid: sizes must be positive");
  }
  if (policy == diffusion::DiffusionGrid::kOfficial) {
    if (official_height < 1 || official_width < 1 || official_height % multiple != 0 ||
        official_width % multiple != 0) {
      throw std::invalid_argument("UnetGrid: the official grid " + std::to_string(official_height) + "x" +
                                  std::to_string(official_width) + " must be a positive multiple of " +
                                  std::to_string(multiple));
    }
    height_ = official_height;
    width_ = official_width;
  } else {
    height_ = round_up(native_height, multiple);
    width_ = round_up(native_width, multiple);
  }
}

torch::Tensor UnetGrid::to_grid(const torch::Tensor& native) const {
  check_map(native, native_height_, native_width_, "to_grid");
  if (policy_ == diffusion::DiffusionGrid::kOfficial) return nearest_resize(native, height_, width_);
  const int64_t pad_w = width_ - native_width_;
  const int64_t pad_h = height_ - native_height_;
  if (pad_w == 0 && pad_h == 0) return native;
  return F::pad(native, F::PadFuncOptions({0, pad_w, 0, pad_h}).mode(torch::kReplicate));
}

torch::Tensor UnetGrid::to_native(const torch::Tensor& grid) const {
  check_map(grid, height_, width_, "to_native");
  if (policy_ == diffusion::DiffusionGrid::kOfficial) return nearest_resize(grid, native_height_, native_width_);
  return grid.slice(2, 0, native_height_).slice(3, 0, native_width_);
}

}  // namespace endoddc::diffusion
