#include "endoddc_ros/frame_input.h"

#include <cmath>
#include <string>

#include "endoddc_ros/conversion_error.h"

namespace endoddc_ros {
namespace {

std::string size_text(uint32_t width, uint32_t height) { return std::to_string(width) + "x" + std::to_string(height); }

}  // namespace

double seconds_between(const ros::Time& from, const ros::Time& to) {
  // Every message stamp is below 2^32 s + 2^32 ns, so its nanoseconds fit an int64, and so does the
  // difference of two of them; exact, for unnormalised stamps (nsec >= 1e9) too.
  return static_cast<double>(static_cast<int64_t>(to.toNSec()) - static_cast<int64_t>(from.toNSec())) * 1e-9;
}

FrameInput frame_from_colour(const sensor_msgs::Image& colour, const sensor_msgs::CameraInfo& info,
                             const ros::Time& sparse_stamp, const FrameChecks& checks) {
  if (info.header.stamp.isZero()) throw ConversionError("CameraInfo has a zero stamp; not used");
  if (colour.header.stamp.isZero()) throw ConversionError("colour image has a zero stamp");
  if (info.width != colour.width || info.height != colour.height) {
    throw ConversionError("CameraInfo is " + size_text(info.width, info.height) + " but the colour image is " +
                          size_text(colour.width, colour.height));
  }
  // The calibration must be the image's own: a CameraInfo is stamped like its image, and one
  // further off than the sparse depth may be is another moment's (a zoom, a re-calibration).
  const double info_skew = std::abs(seconds_between(info.header.stamp, colour.header.stamp));
  if (info_skew > checks.max_stamp_skew_s) {
    throw ConversionError("CameraInfo stamp is " + std::to_string(info_skew) + " s from the colour image's (limit " +
                          std::to_string(checks.max_stamp_skew_s) + " s)");
  }
  const double skew = std::abs(seconds_between(sparse_stamp, colour.header.stamp));
  if (skew > checks.max_stamp_skew_s) {
    throw ConversionError("colour and sparse depth stamps are " + std::to_string(skew) + " s apart (limit " +
                          std::to_string(checks.max_stamp_skew_s) + " s)");
  }
  bool jumped_back = false;
  if (checks.last_stamp) {
    // In nanoseconds, as the skews: an unnormalised stamp (nsec >= 1e9) is the moment it spells.
    const double behind_s = seconds_between(colour.header.stamp, *checks.last_stamp);
    if (behind_s >= 0.0) {  // not newer than the last accepted frame
      jumped_back = behind_s > checks.backward_jump_s;
      if (!jumped_back) {
        throw ConversionError("stale frame: stamp " + std::to_string(colour.header.stamp.toSec()) +
                              " is not newer than the last accepted " + std::to_string(checks.last_stamp->toSec()));
      }
    }
  }
  FrameInput frame;
  frame.stamps_jumped_back = jumped_back;
  frame.colour = colour_from_image(colour);
  frame.input.image = frame.colour.pixels;
  frame.input.channel_order = frame.colour.order;
  frame.input.K = intrinsics_from_camera_info(info);
  frame.header = colour.header;
  frame.info = info;
  frame.received = ros::WallTime::now();
  return frame;
}

FrameInput frame_from_sparse_image(const sensor_msgs::Image& colour, const sensor_msgs::CameraInfo& info,
                                   const sensor_msgs::Image& sparse, const FrameChecks& checks) {
  if (sparse.width != colour.width || sparse.height != colour.height) {
    throw ConversionError("sparse depth is " + size_text(sparse.width, sparse.height) + " but the colour image is " +
                          size_text(colour.width, colour.height) + " (it must be registered to it)");
  }
  // A depth image is read pixel for pixel with the colour one: it must be in the colour camera's
  // frame (registered, e.g. by depth_image_proc/register); a ToF in its own frame publishes points.
  if (!sparse.header.frame_id.empty() && !colour.header.frame_id.empty() &&
      sparse.header.frame_id != colour.header.frame_id) {
    throw ConversionError("sparse depth image is in frame '" + sparse.header.frame_id + "' but the colour image in '" +
                          colour.header.frame_id +
                          "': register it to the colour camera, or publish the sensor's points (sparse_input: points)");
  }
  auto frame = frame_from_colour(colour, info, sparse.header.stamp, checks);
  frame.input.sparse_depth_mm = sparse_depth_mm_from_image(sparse);
  return frame;
}

FrameInput frame_from_sparse_points(const sensor_msgs::Image& colour, const sensor_msgs::CameraInfo& info,
                                    const ros::Time& cloud_stamp, torch::Tensor points_mm, const FrameChecks& checks) {
  auto frame = frame_from_colour(colour, info, cloud_stamp, checks);
  frame.input.sparse_points_mm = std::move(points_mm);
  return frame;
}

}  // namespace endoddc_ros
