// PointCloud2 in (a ToF sensor's or stereo rig's points, any frame) and out (the dense depth as
// XYZRGB through PCL), in the units of REP 103 (metres) at the ROS side.
#pragma once

#include <cstdint>

#include <geometry_msgs/TransformStamped.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <sensor_msgs/PointCloud2.h>
#include <std_msgs/Header.h>
#include <torch/torch.h>

#include "endoddc/data/intrinsics.h"
#include "endoddc_ros/image_conversions.h"

namespace endoddc_ros {

/// The cloud's x, y, z (float32 fields, metres) moved by `camera_from_cloud` (tf2: the cloud's
/// frame into the camera's optical frame), as [N,3] float32 mm. Points with a non-finite
/// coordinate are kept (the pipeline ignores them, as organised ToF clouds carry NaN for pixels
/// without a return). Throws ConversionError for a cloud without float32 x, y, z fields or whose
/// data is shorter than its size says.
torch::Tensor points_mm_from_cloud(const sensor_msgs::PointCloud2& cloud,
                                   const geometry_msgs::TransformStamped& camera_from_cloud);

struct CloudOptions {
  int64_t stride = 1;      ///< every stride-th row and column
  bool organized = false;  ///< true: an H/stride x W/stride grid with NaN points; false: valid points only
};

/// The dense depth [H,W] mm (valid [H,W] bool) back-projected with K (the pipeline's projection)
/// and coloured from the colour image, in metres, with `header` (the camera's optical frame).
pcl::PointCloud<pcl::PointXYZRGB> dense_cloud(const torch::Tensor& depth_mm, const torch::Tensor& valid,
                                              const ColourImage& colour, const endoddc::data::Intrinsics& K,
                                              const std_msgs::Header& header, const CloudOptions& options);

}  // namespace endoddc_ros
