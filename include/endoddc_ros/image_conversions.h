// sensor_msgs/Image and CameraInfo <-> the pipeline's tensors (DESIGN.md §2: the ROS boundary
// speaks metres, the core millimetres; the conversion happens here, once).
//
// Every reader honours the row step (padding after each row) and the is_bigendian flag, checks
// that the data holds height * step bytes, and throws ConversionError naming the problem.
#pragma once

#include <cstdint>
#include <string>

#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <std_msgs/Header.h>
#include <torch/torch.h>

#include "endoddc/data/intrinsics.h"
#include "endoddc/pipeline/completion_pipeline.h"

namespace endoddc_ros {

/// A colour (or grey) image as the pipeline takes it.
struct ColourImage {
  torch::Tensor pixels;  ///< [H,W,3] uint8 (rgb8, bgr8) or [H,W] uint8 (mono8), CPU, contiguous
  endoddc::pipeline::ChannelOrder order = endoddc::pipeline::ChannelOrder::kRgb;
};
/// rgb8, bgr8 or mono8 (and their "8UC3"/"8UC1" aliases as bgr8/mono8, as cv_bridge reads them).
ColourImage colour_from_image(const sensor_msgs::Image& image);

/// This host's byte order, against a message's is_bigendian (multi-byte fields are swapped where
/// they differ).
bool host_is_big_endian();

/// Sparse depth registered to the colour image, in mm ([H,W] float32, 0 = no sample): 16UC1 (mm)
/// or 32FC1 (metres; NaN, +-inf and 0 mean no sample, REP 118). A finite negative depth throws, as
/// does one too large for float32 millimetres (over 3.4e35 m).
torch::Tensor sparse_depth_mm_from_image(const sensor_msgs::Image& image);

/// Pinhole intrinsics of a rectified
/// image: from P (fx = P[0], fy = P[5], cx = P[2], cy = P[6]; Tx and Ty, a stereo baseline, do not
/// move this camera's pixels), from K only where P is all zero (a driver that fills K alone).
/// Throws for all-zero P and K (an uncalibrated camera), a non-positive or non-finite focal length,
/// a size of 0, binning, or a region of interest smaller than the image.
endoddc::data::Intrinsics intrinsics_from_camera_info(const sensor_msgs::CameraInfo& info);

/// Output encodings of dense depth.
enum class DepthEncoding {
  kMetres32,      ///< 32FC1 metres, NaN where invalid (REP 118)
  kMillimetres16, ///< 16UC1 mm, 0 where invalid (depth over 65535 mm is invalid)
};
/// Dense depth [H,W] float mm + validity [H,W] bool as an Image with `header`.
sensor_msgs::ImagePtr depth_image_from_mm(const torch::Tensor& depth_mm, const torch::Tensor& valid,
                                          const std_msgs::Header& header, DepthEncoding encoding);

/// `valid` ([H,W] bool) and depth_mm within [min_m, max_m] metres: the published depth's clip.
torch::Tensor within_clip(const torch::Tensor& depth_mm, const torch::Tensor& valid, double min_m, double max_m);

/// The CameraInfo of the dense depth: the colour camera's, under the depth image's header.
sensor_msgs::CameraInfoPtr depth_camera_info(const sensor_msgs::CameraInfo& colour_info, const std_msgs::Header& header);

}  // namespace endoddc_ros
