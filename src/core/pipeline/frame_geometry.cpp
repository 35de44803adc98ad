#include "endoddc/pipeline/frame_geometry.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "endoddc/common/depth_constants.h"
#include "endoddc/pipeline/input_error.h"

namespace endoddc::pipeline {

const char* to_string(FitMode mode) { return mode == FitMode::kCrop ? "crop" : "pad"; }

FitMode parse_fit_mode(const std::string& name) {
  if (name == "crop") return FitMode::kCrop;
  if (name == "pad") return FitMode::kPad;
  throw std::invalid_argument("fit '" + name + "' is not one of crop, pad");
}

namespace F = torch::nn::functional;

namespace {

void check_size(const char* what, int64_t height, int64_t width) {
  if (height <= 0 || width <= 0) {
    throw InputError(std::string("FrameGeometry: ") + what + " size must be positive, got " +
                     std::to_string(height) + " x " + std::to_string(width) + " (height x width)");
  }
}

// Throws InputError unless `tensor` is a defined floating-point [channels, height, width] tensor.
void check_image(const torch::Tensor& tensor, const char* what, int64_t channels, int64_t height,
                 int64_t width, const char* grid) {
  std::ostringstream problem;
  if (!tensor.defined()) {
    problem << "is undefined";
  } else if (tensor.dim() != 3 || tensor.size(0) != channels || tensor.size(1) != height ||
             tensor.size(2) != width) {
    problem << "has shape " << tensor.sizes();
  } else if (!tensor.is_floating_point()) {
    problem << "has dtype " << tensor.scalar_type();
  } else {
    return;
  }
  std::ostringstream message;
  message << "FrameGeometry: " << what << " must be a float [" << channels << "," << height << ","
          << width << "] tensor (the " << grid << " size), but it " << problem.str();
  throw InputError(message.str());
}

// The header's mapping along one axis: input pixel indices -> network coordinates (float64).
torch::Tensor network_coordinate(const torch::Tensor& input_index, double scale, int64_t offset) {
  return (input_index.to(torch::kDouble) + 0.5) * scale - 0.5 - static_cast<double>(offset);
}

}  // namespace

FrameGeometry::FrameGeometry(int64_t input_height, int64_t input_width, int64_t network_height,
                             int64_t network_width, FitMode mode)
    : input_height_(input_height),
      input_width_(input_width),
      network_height_(network_height),
      network_width_(network_width) {
  check_size("input", input_height, input_width);
  check_size("network", network_height, network_width);
  const double scale_h = static_cast<double>(network_height) / static_cast<double>(input_height);
  const double scale_w = static_cast<double>(network_width) / static_cast<double>(input_width);
  const double scale =
      mode == FitMode::kCrop ? std::max(scale_h, scale_w) : std::min(scale_h, scale_w);
  resized_height_ = std::max<int64_t>(1, std::llround(static_cast<double>(input_height) * scale));
  resized_width_ = std::max<int64_t>(1, std::llround(static_cast<double>(input_width) * scale));
  // Floor, not truncation toward zero, so both fit modes place the window the same way: an odd
  // crop cuts its extra pixel at the bottom / right, an odd pad adds it at the top / left.
  offset_top_ =
      static_cast<int64_t>(std::floor(0.5 * static_cast<double>(resized_height_ - network_height)));
  offset_left_ =
      static_cast<int64_t>(std::floor(0.5 * static_cast<double>(resized_width_ - network_width)));
}

double FrameGeometry::scale_x() const {
  return static_cast<double>(resized_width_) / static_cast<double>(input_width_);
}

double FrameGeometry::scale_y() const {
  return static_cast<double>(resized_height_) / static_cast<double>(input_height_);
}

bool FrameGeometry::identity() const {
  return input_height_ == network_height_ && input_width_ == network_width_;
}

std::pair<double, double> FrameGeometry::to_network(double u, double v) const {
  return {(u + 0.5) * scale_x() - 0.5 - static_cast<double>(offset_left_),
          (v + 0.5) * scale_y() - 0.5 - static_cast<double>(offset_top_)};
}

std::pair<double, double> FrameGeometry::to_input(double u_n, double v_n) const {
  return {(u_n + 0.5 + static_cast<double>(offset_left_)) / scale_x() - 0.5,
          (v_n + 0.5 + static_cast<double>(offset_top_)) / scale_y() - 0.5};
}

data::Intrinsics FrameGeometry::to_network(const data::Intrinsics& K) const {
  if (identity()) return K;
  return K.resized(input_width_, input_height_, resized_width_, resized_height_)
      .cropped(offset_left_, offset_top_);
}

torch::Tensor FrameGeometry::rgb_to_network(const torch::Tensor& rgb) const {
  check_image(rgb, "rgb", 3, input_height_, input_width_, "input");
  if (identity()) return rgb;

  auto resized = rgb.unsqueeze(0);  // [1,3,H',W']
  if (resized_height_ != input_height_ || resized_width_ != input_width_) {
    // Plain bilinear only reads the 2x2 pixels around each sample and aliases when shrinking;
    // the antialiased kernel widens to the pixel footprint (Pillow's resize).
    const bool shrinking = resized_height_ < input_height_ || resized_width_ < input_width_;
    resized =
        F::interpolate(resized, F::InterpolateFuncOptions()
                                    .size(std::vector<int64_t>{resized_height_, resized_width_})
                                    .mode(torch::kBilinear)
                                    .align_corners(false)
                                    .antialias(shrinking));
  }
  // Negative pad amounts crop, so one call covers both fit modes.
  const int64_t pad_left = -offset_left_;
  const int64_t pad_right = network_width_ - resized_width_ + offset_left_;
  const int64_t pad_top = -offset_top_;
  const int64_t pad_bottom = network_height_ - resized_height_ + offset_top_;
  return torch::constant_pad_nd(resized, {pad_left, pad_right, pad_top, pad_bottom}, 0.0)
      .squeeze(0);  // [3,h,w]
}

torch::Tensor FrameGeometry::sparse_to_network(const torch::Tensor& sparse_depth_mm) const {
  check_image(sparse_depth_mm, "sparse depth", 1, input_height_, input_width_, "input");
  const auto has_sample = sparse_depth_mm > kValidDepthThresholdMm;  // [1,H,W], false on NaN
  if (identity()) {
    return sparse_depth_mm.masked_fill(has_sample.logical_not(), 0.0);
  }

  const auto pixels = has_sample[0].nonzero();                      // [N,2] (row, column)
  const auto depth_mm = sparse_depth_mm.masked_select(has_sample);  // [N], same row-major order
  // Nearest network pixel as floor(x + 0.5): a sample exactly between two pixels goes to the
  // right / lower one.
  const auto row_n =
      torch::floor(network_coordinate(pixels.select(1, 0), scale_y(), offset_top_) + 0.5);
  const auto col_n =
      torch::floor(network_coordinate(pixels.select(1, 1), scale_x(), offset_left_) + 0.5);
  const auto inside = (row_n >= 0) & (row_n < static_cast<double>(network_height_)) & (col_n >= 0) &
                      (col_n < static_cast<double>(network_width_));
  const auto flat_index = (row_n.masked_select(inside) * static_cast<double>(network_width_) +
                           col_n.masked_select(inside))
                              .to(torch::kLong);  // [M]
  // amin does not depend on the order of the colliding writes (an index_put_ would), so the
  // nearest depth wins deterministically on every device.
  const auto network_depth_mm =
      torch::zeros({network_height_ * network_width_}, sparse_depth_mm.options())
          .scatter_reduce(0, flat_index, depth_mm.masked_select(inside), "amin",
                          /*include_self=*/false);
  return network_depth_mm.view({1, network_height_, network_width_});
}

torch::Tensor FrameGeometry::network_support() const {
  const auto rows = torch::arange(network_height_, torch::kLong) + offset_top_;  // resized rows
  const auto cols = torch::arange(network_width_, torch::kLong) + offset_left_;
  const auto row_supported = (rows >= 0) & (rows < resized_height_);              // [h]
  const auto col_supported = (cols >= 0) & (cols < resized_width_);               // [w]
  return (row_supported.unsqueeze(1) & col_supported.unsqueeze(0)).unsqueeze(0);  // [1,h,w]
}

FrameGeometry::InputDepth FrameGeometry::depth_to_input(
    const torch::Tensor& network_depth_mm) const {
  check_image(network_depth_mm, "network depth", 1, network_height_, network_width_, "network");
  const auto device = network_depth_mm.device();
  if (identity()) {
    return {network_depth_mm, torch::ones({1, input_height_, input_width_},
                                          torch::dtype(torch::kBool).device(device))};
  }

  // One axis at a time (the mapping is separable): the input pixel centres in network
  // coordinates, whether they fall on the supported network pixels [first, last] (extended by
  // half a pixel, the extent of those pixels), and the bilinear taps clamped into that range so
  // that padding never contributes.
  struct AxisTaps {
    torch::Tensor inside;  // [n] bool
    torch::Tensor lower;   // [n] long, network index of the lower tap
    torch::Tensor upper;   // [n] long
    torch::Tensor weight;  // [n] weight of the upper tap, in the depth's dtype
  };
  const auto axis_taps = [&](int64_t count, double scale, int64_t offset, int64_t resized,
                             int64_t network) {
    const double first = static_cast<double>(std::max<int64_t>(0, -offset));
    const double last = static_cast<double>(std::min(network, resized - offset) - 1);
    const auto coordinate = network_coordinate(
        torch::arange(count, torch::dtype(torch::kLong).device(device)), scale, offset);
    const auto clamped = coordinate.clamp(first, last);
    const auto lower = clamped.floor();
    AxisTaps taps;
    taps.inside = (coordinate >= first - 0.5) & (coordinate <= last + 0.5);
    taps.lower = lower.to(torch::kLong);
    taps.upper = (lower + 1).clamp_max(last).to(torch::kLong);
    taps.weight = (clamped - lower).to(network_depth_mm.scalar_type());
    return taps;
  };
  const auto rows =
      axis_taps(input_height_, scale_y(), offset_top_, resized_height_, network_height_);
  const auto cols =
      axis_taps(input_width_, scale_x(), offset_left_, resized_width_, network_width_);

  const auto wx = cols.weight.unsqueeze(0);  // [1,W]
  const auto wy = rows.weight.unsqueeze(1);  // [H,1]
  const auto along_columns = [&](const torch::Tensor& rows_mm) {  // [H,w] -> [H,W]
    return rows_mm.index_select(1, cols.lower) * (1 - wx) +
           rows_mm.index_select(1, cols.upper) * wx;
  };
  const auto network_mm = network_depth_mm[0];                             // [h,w]
  const auto top_mm = along_columns(network_mm.index_select(0, rows.lower));     // [H,W]
  const auto bottom_mm = along_columns(network_mm.index_select(0, rows.upper));  // [H,W]
  const auto depth_mm = (top_mm * (1 - wy) + bottom_mm * wy).unsqueeze(0);       // [1,H,W]

  const auto valid = (rows.inside.unsqueeze(1) & cols.inside.unsqueeze(0)).unsqueeze(0);  // [1,H,W]
  return {depth_mm.masked_fill(valid.logical_not(), 0.0), valid};
}

}  // namespace endoddc::pipeline
