#include "endoddc_ros/image_conversions.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

#include <boost/make_shared.hpp>
#include <sensor_msgs/image_encodings.h>

#include "endoddc_ros/conversion_error.h"

namespace endoddc_ros {
namespace enc = sensor_msgs::image_encodings;

bool host_is_big_endian() {
  const uint16_t probe = 1;
  uint8_t first = 0;
  std::memcpy(&first, &probe, 1);
  return first == 0;
}

namespace {

// Rows of `bytes_per_pixel * width` bytes copied out of a stepped buffer into a tensor of `shape`.
torch::Tensor copy_rows(const sensor_msgs::Image& image, int64_t bytes_per_pixel, torch::Dtype dtype,
                        std::vector<int64_t> shape) {
  if (image.height == 0 || image.width == 0) throw ConversionError("image '" + image.encoding + "' of size 0");
  const uint64_t row_bytes = static_cast<uint64_t>(image.width) * static_cast<uint64_t>(bytes_per_pixel);
  if (image.step < row_bytes) {
    throw ConversionError("image step " + std::to_string(image.step) + " is shorter than a row of " +
                          std::to_string(row_bytes) + " bytes (" + image.encoding + ", width " +
                          std::to_string(image.width) + ")");
  }
  const uint64_t needed = static_cast<uint64_t>(image.step) * (image.height - 1) + row_bytes;
  if (image.data.size() < needed) {
    throw ConversionError("image data holds " + std::to_string(image.data.size()) + " bytes, " +
                          std::to_string(needed) + " needed for " + std::to_string(image.height) + " rows of step " +
                          std::to_string(image.step));
  }
  auto out = torch::empty(shape, torch::TensorOptions().dtype(dtype));
  auto* dst = static_cast<uint8_t*>(out.data_ptr());
  for (uint32_t row = 0; row < image.height; ++row) {
    std::memcpy(dst + row * row_bytes, image.data.data() + static_cast<uint64_t>(row) * image.step, row_bytes);
  }
  // Multi-byte values in the other byte order are swapped in place.
  if (bytes_per_pixel > 1 && dtype != torch::kUInt8 && static_cast<bool>(image.is_bigendian) != host_is_big_endian()) {
    const int64_t size = out.element_size();
    for (int64_t i = 0, n = out.numel(); i < n; ++i) std::reverse(dst + i * size, dst + (i + 1) * size);
  }
  return out;
}

}  // namespace

ColourImage colour_from_image(const sensor_msgs::Image& image) {
  const auto h = static_cast<int64_t>(image.height), w = static_cast<int64_t>(image.width);
  ColourImage out;
  if (image.encoding == enc::RGB8 || image.encoding == enc::BGR8 || image.encoding == enc::TYPE_8UC3) {
    out.pixels = copy_rows(image, 3, torch::kUInt8, {h, w, 3});
    out.order = image.encoding == enc::RGB8 ? endoddc::pipeline::ChannelOrder::kRgb
                                            : endoddc::pipeline::ChannelOrder::kBgr;
  } else if (image.encoding == enc::MONO8 || image.encoding == enc::TYPE_8UC1) {
    out.pixels = copy_rows(image, 1, torch::kUInt8, {h, w});
  } else {
    throw ConversionError("colour image encoding '" + image.encoding + "' is not supported (rgb8, bgr8, mono8)");
  }
  return out;
}

torch::Tensor sparse_depth_mm_from_image(const sensor_msgs::Image& image) {
  const auto h = static_cast<int64_t>(image.height), w = static_cast<int64_t>(image.width);
  torch::Tensor depth_mm;
  if (image.encoding == enc::TYPE_16UC1 || image.encoding == enc::MONO16) {
    depth_mm = copy_rows(image, 2, torch::kInt16, {h, w}).to(torch::kInt32).bitwise_and(0xFFFF).to(torch::kFloat);
  } else if (image.encoding == enc::TYPE_32FC1) {
    const auto metres = copy_rows(image, 4, torch::kFloat, {h, w});
    // -Inf is REP 118's "too close" (no sample); a finite negative depth is a broken sensor.
    const auto negative = torch::isfinite(metres) & (metres < 0);
    if (negative.any().item<bool>()) {
      throw ConversionError("sparse depth holds negative values (min " +
                            std::to_string(metres.masked_select(negative).min().item<float>()) + " m)");
    }
    // NaN and +-inf are "no return" (REP 118); 0 is no sample.
    const auto finite = torch::isfinite(metres);
    const auto millimetres = metres * 1000.0f;
    // A finite depth beyond float's range in mm (over 3.4e35 m) is a broken sensor too; it would
    // reach the pipeline as an infinite sample.
    const auto overflow = finite & ~torch::isfinite(millimetres);
    if (overflow.any().item<bool>()) {
      throw ConversionError("sparse depth holds values too large for float32 millimetres (max " +
                            std::to_string(metres.masked_select(overflow).max().item<float>()) + " m)");
    }
    depth_mm = torch::where(finite, millimetres, torch::zeros_like(metres));
  } else {
    throw ConversionError("sparse depth encoding '" + image.encoding + "' is not supported (16UC1 mm, 32FC1 m)");
  }
  return depth_mm.contiguous();
}

endoddc::data::Intrinsics intrinsics_from_camera_info(const sensor_msgs::CameraInfo& info) {
  if (info.width == 0 || info.height == 0) throw ConversionError("CameraInfo has a size of 0");
  if (info.binning_x > 1 || info.binning_y > 1) {
    throw ConversionError("CameraInfo has binning " + std::to_string(info.binning_x) + "x" +
                          std::to_string(info.binning_y) + "; binned images are not supported (publish them unbinned)");
  }
  const auto& roi = info.roi;
  const bool full_roi = roi.x_offset == 0 && roi.y_offset == 0 &&
                        ((roi.width == 0 && roi.height == 0) || (roi.width == info.width && roi.height == info.height));
  if (!full_roi) {
    throw ConversionError("CameraInfo has a region of interest (" + std::to_string(roi.width) + "x" +
                          std::to_string(roi.height) + " at " + std::to_string(roi.x_offset) + "," +
                          std::to_string(roi.y_offset) + "); cropped images are not supported");
  }
  // The images endoddc takes are rectified (image_rect): their camera is P's left 3x3, as
  // image_geometry::PinholeCameraModel has it; K (the raw camera) only where P was never filled.
  bool p_zero = true;
  for (double p : info.P) p_zero = p_zero && p == 0.0;
  bool k_zero = true;
  for (double k : info.K) k_zero = k_zero && k == 0.0;
  if (p_zero && k_zero) throw ConversionError("CameraInfo has an all-zero P and K (uncalibrated camera)");
  endoddc::data::Intrinsics K;
  const char* source = p_zero ? "K" : "P";
  if (p_zero) {
    K.fx = info.K[0];
    K.fy = info.K[4];
    K.cx = info.K[2];
    K.cy = info.K[5];
  } else {
    K.fx = info.P[0];
    K.fy = info.P[5];
    K.cx = info.P[2];
    K.cy = info.P[6];
  }
  if (!(std::isfinite(K.fx) && std::isfinite(K.fy) && K.fx > 0 && K.fy > 0 && std::isfinite(K.cx) &&
        std::isfinite(K.cy))) {
    throw ConversionError(std::string("CameraInfo ") + source +
                          " has a non-positive or non-finite focal length or principal point");
  }
  return K;
}

sensor_msgs::ImagePtr depth_image_from_mm(const torch::Tensor& depth_mm, const torch::Tensor& valid,
                                          const std_msgs::Header& header, DepthEncoding encoding) {
  TORCH_CHECK(depth_mm.dim() == 2 && valid.sizes() == depth_mm.sizes(), "depth_image_from_mm: [H,W] depth and mask");
  const auto depth = depth_mm.to(torch::kCPU, torch::kFloat);
  const auto mask = valid.to(torch::kCPU, torch::kBool);
  auto image = boost::make_shared<sensor_msgs::Image>();
  image->header = header;
  image->height = static_cast<uint32_t>(depth.size(0));
  image->width = static_cast<uint32_t>(depth.size(1));
  image->is_bigendian = host_is_big_endian();
  torch::Tensor values;
  if (encoding == DepthEncoding::kMetres32) {
    image->encoding = enc::TYPE_32FC1;
    values = torch::where(mask, depth / 1000.0f, torch::full_like(depth, std::numeric_limits<float>::quiet_NaN()));
  } else {
    image->encoding = enc::TYPE_16UC1;
    const auto representable = mask & (depth <= 65535.0f);
    values = torch::where(representable, depth.round(), torch::zeros_like(depth)).to(torch::kInt32).to(torch::kInt16);
  }
  values = values.contiguous();
  image->step = static_cast<uint32_t>(image->width * values.element_size());
  const auto* bytes = static_cast<const uint8_t*>(values.data_ptr());
  image->data.assign(bytes, bytes + values.numel() * values.element_size());
  return image;
}

torch::Tensor within_clip(const torch::Tensor& depth_mm, const torch::Tensor& valid, double min_m, double max_m) {
  return valid & (depth_mm >= min_m * 1000.0) & (depth_mm <= max_m * 1000.0);
}

sensor_msgs::CameraInfoPtr depth_camera_info(const sensor_msgs::CameraInfo& colour_info, const std_msgs::Header& header) {
  auto info = boost::make_shared<sensor_msgs::CameraInfo>(colour_info);
  info->header = header;
  return info;
}

}  // namespace endoddc_ros
