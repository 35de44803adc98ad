// The callbacks' checks: sizes, calibration and stamps decide whether a frame is used.
#include "endoddc_ros/frame_input.h"

#include <gtest/gtest.h>

#include <sensor_msgs/image_encodings.h>

#include "endoddc_ros/conversion_error.h"

namespace endoddc_ros {
namespace {

namespace enc = sensor_msgs::image_encodings;

sensor_msgs::Image image(const std::string& encoding, uint32_t bytes, double stamp) {
  sensor_msgs::Image m;
  m.header.stamp = ros::Time(stamp);
  m.header.frame_id = "camera_optical_frame";
  m.encoding = encoding;
  m.height = 4;
  m.width = 6;
  m.step = 6 * bytes;
  m.data.assign(m.step * 4, 0);
  return m;
}

sensor_msgs::CameraInfo info(double stamp) {
  sensor_msgs::CameraInfo i;
  i.header.stamp = ros::Time(stamp);
  i.width = 6;
  i.height = 4;
  i.K = {50, 0, 2.5, 0, 50, 1.5, 0, 0, 1};
  return i;
}

TEST(FrameInput, AGoodFrameCarriesHeaderIntrinsicsAndDepth) {
  auto sparse = image(enc::TYPE_16UC1, 2, 10.0);
  sparse.data[0] = 40;  // 40 mm at pixel (0, 0)
  const auto frame = frame_from_sparse_image(image(enc::BGR8, 3, 10.0), info(10.0), sparse, {});
  EXPECT_EQ(frame.header.frame_id, "camera_optical_frame");
  EXPECT_EQ(frame.input.K.fx, 50.0);
  EXPECT_EQ(frame.input.channel_order, endoddc::pipeline::ChannelOrder::kBgr);
  EXPECT_EQ(frame.input.sparse_depth_mm[0][0].item<float>(), 40.0f);
  EXPECT_FALSE(frame.input.sparse_points_mm.defined());
}

TEST(FrameInput, BadFramesAreRejectedWithTheirReason) {
  auto expect_reject = [](auto make, const std::string& fragment) {
    try {
      make();
      ADD_FAILURE() << "accepted a frame that should fail with '" << fragment << "'";
    } catch (const ConversionError& e) {
      EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
    }
  };
  const auto colour = image(enc::RGB8, 3, 10.0);
  const auto sparse = image(enc::TYPE_32FC1, 4, 10.0);
  expect_reject([&] { frame_from_sparse_image(colour, info(0.0), sparse, {}); }, "zero stamp");
  auto uncalibrated = info(10.0);
  uncalibrated.K.fill(0.0);
  expect_reject([&] { frame_from_sparse_image(colour, uncalibrated, sparse, {}); }, "all-zero P and K");
  auto small = sparse;
  small.width = 3;
  small.step = 12;
  expect_reject([&] { frame_from_sparse_image(colour, info(10.0), small, {}); }, "registered");
  auto other_info = info(10.0);
  other_info.width = 8;
  expect_reject([&] { frame_from_sparse_image(colour, other_info, sparse, {}); }, "CameraInfo is 8x4");
  expect_reject([&] { frame_from_sparse_image(colour, info(10.0), image(enc::TYPE_32FC1, 4, 10.2), {}); }, "apart");
  // The calibration belongs to its image: stamped within the skew limit, or the frame is dropped.
  expect_reject([&] { frame_from_sparse_image(colour, info(10.3), sparse, {}); }, "CameraInfo stamp");
  EXPECT_NO_THROW(frame_from_sparse_image(colour, info(10.01), sparse, {}));
  // A sparse depth image in another camera's frame is not registered to the colour image.
  auto unregistered = sparse;
  unregistered.header.frame_id = "tof_optical_frame";
  expect_reject([&] { frame_from_sparse_image(colour, info(10.0), unregistered, {}); }, "tof_optical_frame");
  auto unnamed = sparse;  // a frame_id left empty names nothing to compare
  unnamed.header.frame_id.clear();
  EXPECT_NO_THROW(frame_from_sparse_image(colour, info(10.0), unnamed, {}));
  FrameChecks after;
  after.last_stamp = ros::Time(10.0);
  expect_reject([&] { frame_from_sparse_image(colour, info(10.0), sparse, after); }, "stale");
  // Out of order by less than a second: stale. A second and more back: a restarted source, whose
  // frames are used again (and flagged, so the nodelet restarts the rule and warns once).
  after.last_stamp = ros::Time(10.5);
  expect_reject([&] { frame_from_sparse_image(colour, info(10.0), sparse, after); }, "stale");
  after.last_stamp = ros::Time(40.0);
  const auto restarted = frame_from_sparse_image(colour, info(10.0), sparse, after);
  EXPECT_TRUE(restarted.stamps_jumped_back);
  EXPECT_FALSE(frame_from_sparse_image(colour, info(10.0), sparse, {}).stamps_jumped_back);
  expect_reject([&] { frame_from_sparse_image(image(enc::RGBA8, 4, 10.0), info(10.0), sparse, {}); }, "rgba8");
  expect_reject([&] { frame_from_sparse_image(colour, info(10.0), image(enc::MONO8, 1, 10.0), {}); }, "mono8");
  // Points: the same colour checks, the points kept as given.
  const auto points = torch::tensor({{0.0f, 0.0f, 30.0f}});
  const auto frame = frame_from_sparse_points(colour, info(10.0), ros::Time(10.01), points, {});
  EXPECT_TRUE(torch::equal(frame.input.sparse_points_mm, points));
  expect_reject([&] { frame_from_sparse_points(colour, info(10.0), ros::Time(11.0), points, {}); }, "apart");
}

// Found by fuzz/ros_messages_fuzzer: a message's stamp may be any uint32 seconds, and ros::Time's
// difference of two stamps over 2^31 s apart threw std::runtime_error, not a ConversionError.
TEST(FrameInput, StampsFarApartAreRefusedAsSkewNotAsAnError) {
  const auto colour = image(enc::RGB8, 3, 10.0);
  const auto sparse = image(enc::TYPE_16UC1, 2, 10.0);
  auto far_info = info(10.0);
  far_info.header.stamp.sec = 4000000000u;
  try {
    frame_from_sparse_image(colour, far_info, sparse, {});
    ADD_FAILURE() << "accepted a CameraInfo 126 years off";
  } catch (const ConversionError& e) {
    EXPECT_NE(std::string(e.what()).find("CameraInfo stamp"), std::string::npos) << e.what();
  }
  EXPECT_THROW(frame_from_sparse_points(colour, info(10.0), ros::Time(4000000000.0), torch::zeros({0, 3}), {}),
               ConversionError);
  // The last accepted frame 126 years ahead: a jump back (a reset clock), accepted and flagged.
  FrameChecks after;
  after.last_stamp = ros::Time(4000000000.0);
  EXPECT_TRUE(frame_from_sparse_image(colour, info(10.0), sparse, after).stamps_jumped_back);
  EXPECT_DOUBLE_EQ(seconds_between(ros::Time(4000000000.0), ros::Time(1.5)), 1.5 - 4000000000.0);
  // An unnormalised stamp (nsec over 1e9) is the moment it spells: (9 s, 1.5e9 ns) is 10.5 s.
  ros::Time unnormalised;
  unnormalised.sec = 9;
  unnormalised.nsec = 1500000000u;
  EXPECT_DOUBLE_EQ(seconds_between(ros::Time(10.0), unnormalised), 0.5);
  after.last_stamp = unnormalised;
  try {
    frame_from_sparse_image(colour, info(10.0), sparse, after);
    ADD_FAILURE() << "accepted a frame 0.5 s older than the last one";
  } catch (const ConversionError& e) {
    EXPECT_NE(std::string(e.what()).find("stale"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace endoddc_ros
