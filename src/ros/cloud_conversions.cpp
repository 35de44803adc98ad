#include "endoddc_ros/cloud_conversions.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <limits>
#include <string>

#include <pcl_conversions/pcl_conversions.h>
#include <tf2/LinearMath/Transform.h>

#include "endoddc/pipeline/projection.h"
#include "endoddc_ros/conversion_error.h"

namespace endoddc_ros {

torch::Tensor points_mm_from_cloud(const sensor_msgs::PointCloud2& cloud,
                                   const geometry_msgs::TransformStamped& camera_from_cloud) {
  std::array<uint32_t, 3> offsets{};
  const char* names[] = {"x", "y", "z"};
  for (size_t axis = 0; axis < 3; ++axis) {
    bool found = false;
    for (const auto& field : cloud.fields) {
      if (field.name == names[axis]) {
        if (field.datatype != sensor_msgs::PointField::FLOAT32 || field.count != 1) {
          throw ConversionError(std::string("sparse cloud field '") + names[axis] + "' is not one float32");
        }
        if (static_cast<uint64_t>(field.offset) + sizeof(float) > cloud.point_step) {
          throw ConversionError(std::string("sparse cloud field '") + names[axis] + "' at offset " +
                                std::to_string(field.offset) + " lies outside its " +
                                std::to_string(cloud.point_step) + "-byte point");
        }
        offsets[axis] = field.offset;
        found = true;
      }
    }
    if (!found) throw ConversionError(std::string("sparse cloud has no '") + names[axis] + "' field");
  }
  const uint64_t points = static_cast<uint64_t>(cloud.width) * cloud.height;
  // Rows may be padded (row_step > width * point_step): each row starts at its own row_step.
  const uint64_t row_bytes = static_cast<uint64_t>(cloud.width) * cloud.point_step;
  if (cloud.point_step == 0 || cloud.row_step < row_bytes ||
      (cloud.height > 0 && cloud.data.size() < static_cast<uint64_t>(cloud.row_step) * (cloud.height - 1) + row_bytes)) {
    throw ConversionError("sparse cloud data (" + std::to_string(cloud.data.size()) + " bytes) is shorter than its " +
                          std::to_string(points) + " points need");
  }
  // Nothing to read, however many rows of width 0 the cloud claims (up to 2^32 - 1 of them, each
  // an iteration of the loop below that stalled the callback for seconds).
  if (points == 0) return torch::empty({0, 3}, torch::kFloat);
  const auto& q = camera_from_cloud.transform.rotation;
  const auto& t = camera_from_cloud.transform.translation;
  const tf2::Transform camera_from_sensor(tf2::Quaternion(q.x, q.y, q.z, q.w), tf2::Vector3(t.x, t.y, t.z));
  const bool swap = static_cast<bool>(cloud.is_bigendian) != host_is_big_endian();
  auto read_float = [swap](const uint8_t* at) {
    std::array<uint8_t, 4> bytes;
    std::memcpy(bytes.data(), at, 4);
    if (swap) std::reverse(bytes.begin(), bytes.end());
    float value;
    std::memcpy(&value, bytes.data(), 4);
    return value;
  };
  auto out = torch::empty({static_cast<int64_t>(points), 3}, torch::kFloat);
  auto acc = out.accessor<float, 2>();
  int64_t i = 0;
  for (uint32_t row = 0; row < cloud.height; ++row) {
    const uint8_t* row_start = cloud.data.data() + static_cast<uint64_t>(row) * cloud.row_step;
    for (uint32_t col = 0; col < cloud.width; ++col, ++i) {
      const uint8_t* point = row_start + static_cast<uint64_t>(col) * cloud.point_step;
      const tf2::Vector3 moved = camera_from_sensor * tf2::Vector3(read_float(point + offsets[0]),
                                                                    read_float(point + offsets[1]),
                                                                    read_float(point + offsets[2]));
      acc[i][0] = static_cast<float>(moved.x()) * 1000.0f;
      acc[i][1] = static_cast<float>(moved.y()) * 1000.0f;
      acc[i][2] = static_cast<float>(moved.z()) * 1000.0f;
    }
  }
  return out;
}

pcl::PointCloud<pcl::PointXYZRGB> dense_cloud(const torch::Tensor& depth_mm, const torch::Tensor& valid,
                                              const ColourImage& colour, const endoddc::data::Intrinsics& K,
                                              const std_msgs::Header& header, const CloudOptions& options) {
  TORCH_CHECK(options.stride >= 1, "dense_cloud: stride must be >= 1");
  const auto depth = depth_mm.to(torch::kCPU, torch::kFloat);
  const int64_t height = depth.size(0), width = depth.size(1);
  TORCH_CHECK(colour.pixels.size(0) == height && colour.pixels.size(1) == width,
              "dense_cloud: colour image and depth differ in size");
  const auto xyz_mm = endoddc::pipeline::back_project(depth, K, valid.to(torch::kCPU, torch::kBool));  // [H,W,3]
  const auto xyz = xyz_mm.contiguous();
  const auto a = xyz.accessor<float, 3>();
  const auto pixels = colour.pixels.contiguous();
  const auto* rgb = pixels.data_ptr<uint8_t>();
  const bool grey = pixels.dim() == 2;
  const bool bgr = colour.order == endoddc::pipeline::ChannelOrder::kBgr;

  pcl::PointCloud<pcl::PointXYZRGB> cloud;
  const int64_t rows = (height + options.stride - 1) / options.stride;
  const int64_t cols = (width + options.stride - 1) / options.stride;
  cloud.reserve(static_cast<size_t>(rows * cols));
  constexpr float kNan = std::numeric_limits<float>::quiet_NaN();
  for (int64_t v = 0; v < height; v += options.stride) {
    for (int64_t u = 0; u < width; u += options.stride) {
      const bool ok = std::isfinite(a[v][u][2]);
      if (!ok && !options.organized) continue;
      pcl::PointXYZRGB p;
      p.x = ok ? a[v][u][0] / 1000.0f : kNan;
      p.y = ok ? a[v][u][1] / 1000.0f : kNan;
      p.z = ok ? a[v][u][2] / 1000.0f : kNan;
      const uint8_t* px = rgb + (v * width + u) * (grey ? 1 : 3);
      p.r = grey ? px[0] : px[bgr ? 2 : 0];
      p.g = grey ? px[0] : px[1];
      p.b = grey ? px[0] : px[bgr ? 0 : 2];
      cloud.push_back(p);
    }
  }
  if (options.organized) {
    cloud.width = static_cast<uint32_t>(cols);
    cloud.height = static_cast<uint32_t>(rows);
    cloud.is_dense = false;
  } else {
    cloud.width = static_cast<uint32_t>(cloud.size());
    cloud.height = 1;
    cloud.is_dense = true;
  }
  pcl_conversions::toPCL(header, cloud.header);
  return cloud;
}

}  // namespace endoddc_ros
