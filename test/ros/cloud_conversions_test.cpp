// PointCloud2 in (fields, sizes, the tf2 move into the camera frame) and the XYZRGB cloud out.
#include "endoddc_ros/cloud_conversions.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>

#include <sensor_msgs/point_cloud2_iterator.h>

#include "endoddc/pipeline/projection.h"
#include "endoddc_ros/conversion_error.h"

namespace endoddc_ros {
namespace {

sensor_msgs::PointCloud2 make_cloud(const std::vector<std::array<float, 3>>& points, const std::string& frame) {
  sensor_msgs::PointCloud2 cloud;
  cloud.header.frame_id = frame;
  sensor_msgs::PointCloud2Modifier modifier(cloud);
  modifier.setPointCloud2FieldsByString(1, "xyz");
  modifier.resize(points.size());
  sensor_msgs::PointCloud2Iterator<float> x(cloud, "x"), y(cloud, "y"), z(cloud, "z");
  for (const auto& p : points) {
    *x = p[0];
    *y = p[1];
    *z = p[2];
    ++x, ++y, ++z;
  }
  return cloud;
}

geometry_msgs::TransformStamped identity() {
  geometry_msgs::TransformStamped t;
  t.transform.rotation.w = 1.0;
  return t;
}

TEST(CloudConversions, PointsInMillimetresAfterTheTransform) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const auto cloud = make_cloud({{0.01f, -0.02f, 0.05f}, {nan, nan, nan}}, "tof");
  const auto same = points_mm_from_cloud(cloud, identity());
  ASSERT_EQ(same.sizes(), (std::vector<int64_t>{2, 3}));
  EXPECT_NEAR(same[0][0].item<float>(), 10.0f, 1e-4);
  EXPECT_NEAR(same[0][2].item<float>(), 50.0f, 1e-4);
  EXPECT_TRUE(std::isnan(same[1][2].item<float>()));  // kept; the projection ignores it

  // The ToF frame 5 mm to the right of the camera and turned 90 degrees about z: a point at
  // (x, y, z) there is at (-y + 5 mm, x, z) in the camera's frame.
  auto t = identity();
  t.transform.translation.x = 0.005;
  t.transform.rotation.z = std::sqrt(0.5);
  t.transform.rotation.w = std::sqrt(0.5);
  const auto moved = points_mm_from_cloud(make_cloud({{0.01f, -0.02f, 0.05f}}, "tof"), t);
  EXPECT_NEAR(moved[0][0].item<float>(), 25.0f, 1e-3);
  EXPECT_NEAR(moved[0][1].item<float>(), 10.0f, 1e-3);
  EXPECT_NEAR(moved[0][2].item<float>(), 50.0f, 1e-3);

  auto no_z = cloud;
  no_z.fields.pop_back();
  EXPECT_THROW(points_mm_from_cloud(no_z, identity()), ConversionError);
  auto short_data = cloud;
  short_data.data.resize(short_data.data.size() - 4);
  EXPECT_THROW(points_mm_from_cloud(short_data, identity()), ConversionError);
  auto doubles = cloud;
  doubles.fields[0].datatype = sensor_msgs::PointField::FLOAT64;
  EXPECT_THROW(points_mm_from_cloud(doubles, identity()), ConversionError);
  auto outside = cloud;
  outside.fields[2].offset = outside.point_step - 2;
  EXPECT_THROW(points_mm_from_cloud(outside, identity()), ConversionError);
}

// An organised cloud whose rows are padded (row_step > width * point_step), as some drivers align
// them: each row is read from its own start, the padding (garbage here) never.
TEST(CloudConversions, PaddedRowsAreReadByRowStep) {
  const std::vector<std::array<float, 3>> points = {
      {0.01f, 0.02f, 0.03f}, {0.04f, 0.05f, 0.06f}, {0.07f, 0.08f, 0.09f},
      {0.10f, 0.11f, 0.12f}, {0.13f, 0.14f, 0.15f}, {0.16f, 0.17f, 0.18f}};
  const auto packed = make_cloud(points, "tof");
  sensor_msgs::PointCloud2 padded = packed;
  padded.height = 2;
  padded.width = 3;
  const uint32_t padding = 20;
  padded.row_step = 3 * packed.point_step + padding;
  padded.data.assign(static_cast<size_t>(padded.row_step) * 2, 0xAB);
  for (uint32_t row = 0; row < 2; ++row) {
    std::memcpy(padded.data.data() + row * padded.row_step, packed.data.data() + row * 3 * packed.point_step,
                3 * packed.point_step);
  }
  const auto read = points_mm_from_cloud(padded, identity());
  ASSERT_EQ(read.size(0), 6);
  for (int64_t i = 0; i < 6; ++i) {
    for (int64_t a = 0; a < 3; ++a) EXPECT_NEAR(read[i][a].item<float>(), points[i][a] * 1000.0f, 1e-3) << i << "," << a;
  }
  // The last row needs no padding after it.
  padded.data.resize(padded.data.size() - padding);
  EXPECT_TRUE(torch::equal(points_mm_from_cloud(padded, identity()), read));
  padded.data.resize(padded.data.size() - 1);
  EXPECT_THROW(points_mm_from_cloud(padded, identity()), ConversionError);

  // Big-endian data on a little-endian host (or the reverse) is byte-swapped.
  sensor_msgs::PointCloud2 swapped = packed;
  swapped.is_bigendian = !packed.is_bigendian;
  for (size_t at = 0; at + 4 <= swapped.data.size(); at += 4) std::reverse(swapped.data.begin() + at, swapped.data.begin() + at + 4);
  EXPECT_TRUE(torch::allclose(points_mm_from_cloud(swapped, identity()), points_mm_from_cloud(packed, identity())));
}

// Found by fuzz/ros_messages_fuzzer: a cloud of width 0 claiming 2^32 - 1 rows passes every size
// check (it has no points) and was read row by row, stalling the callback for seconds.
TEST(CloudConversions, AnEmptyCloudOfManyRowsIsReadAtOnce) {
  auto empty = make_cloud({}, "tof");
  empty.width = 0;
  empty.height = std::numeric_limits<uint32_t>::max();
  empty.row_step = 0;
  const auto start = std::chrono::steady_clock::now();
  const auto points = points_mm_from_cloud(empty, identity());
  EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::milliseconds(100));
  EXPECT_EQ(points.sizes(), (std::vector<int64_t>{0, 3}));
  // Its layout is still checked: a cloud without fields is refused, empty or not.
  empty.fields.clear();
  EXPECT_THROW(points_mm_from_cloud(empty, identity()), ConversionError);
}

TEST(CloudConversions, DenseCloudFieldsSizesAndColours) {
  const int64_t h = 4, w = 6;
  const endoddc::data::Intrinsics K{100.0, 110.0, 2.5, 1.5};
  auto depth_mm = torch::full({h, w}, 40.0f);
  auto valid = torch::ones({h, w}, torch::kBool);
  valid[0][0] = false;
  ColourImage colour;
  colour.pixels = torch::zeros({h, w, 3}, torch::kUInt8);
  colour.pixels.select(2, 0).fill_(200);  // red in RGB order
  colour.order = endoddc::pipeline::ChannelOrder::kRgb;
  std_msgs::Header header;
  header.frame_id = "camera_optical_frame";
  header.stamp = ros::Time(3, 0);

  const auto skipped = dense_cloud(depth_mm, valid, colour, K, header, {1, false});
  EXPECT_EQ(skipped.size(), static_cast<size_t>(h * w - 1));
  EXPECT_EQ(skipped.height, 1u);
  EXPECT_TRUE(skipped.is_dense);
  EXPECT_EQ(skipped.header.frame_id, header.frame_id);
  // The first point is pixel (v 0, u 1), pixel (0, 0) being invalid: x = (u - cx) z / fx, y = (v - cy) z / fy.
  const auto& p = skipped.points.front();
  EXPECT_NEAR(p.x, (1 - 2.5) * 0.04 / 100.0, 1e-7);
  EXPECT_NEAR(p.y, (0 - 1.5) * 0.04 / 110.0, 1e-7);
  EXPECT_NEAR(p.z, 0.04, 1e-7);
  EXPECT_EQ(p.r, 200);
  EXPECT_EQ(p.b, 0);

  const auto organized = dense_cloud(depth_mm, valid, colour, K, header, {2, true});
  EXPECT_EQ(organized.width, 3u);
  EXPECT_EQ(organized.height, 2u);
  EXPECT_FALSE(organized.is_dense);
  EXPECT_TRUE(std::isnan(organized.at(0, 0).z));  // the invalid pixel stays as NaN
  EXPECT_NEAR(organized.at(1, 1).z, 0.04, 1e-7);  // pixel (2, 2)

  colour.order = endoddc::pipeline::ChannelOrder::kBgr;
  EXPECT_EQ(dense_cloud(depth_mm, valid, colour, K, header, {1, false}).points.front().b, 200);
}

}  // namespace
}  // namespace endoddc_ros
