// One synchronised frame (colour + CameraInfo + sparse depth) checked and turned into the
// pipeline's input. What the nodelet's callbacks do, and all they do (no tensor maths in the
// nodelet): every problem is a ConversionError naming it, so the frame is dropped with a reason.
#pragma once

#include <optional>

#include <ros/time.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <torch/torch.h>

#include "endoddc/pipeline/completion_pipeline.h"
#include "endoddc_ros/image_conversions.h"

namespace endoddc_ros {

/// A frame ready for the worker.
struct FrameInput {
  endoddc::pipeline::CompletionInput input;
  ColourImage colour;             ///< for the cloud's colours (shares input.image)
  std_msgs::Header header;        ///< the colour image's: stamp and optical frame of every output
  sensor_msgs::CameraInfo info;   ///< republished with the depth
  ros::WallTime received;         ///< when the callback got it (for the end-to-end latency)
  /// Its stamp is more than FrameChecks::backward_jump_s behind the last accepted one: a new
  /// timeline (a looped or restarted bag, a reset simulated clock), accepted; the caller restarts
  /// the stale-frame rule from it and says so once.
  bool stamps_jumped_back = false;
};

/// Checks applied to every frame.
struct FrameChecks {
  double max_stamp_skew_s = 0.05;   ///< |colour - sparse stamp| and |colour - CameraInfo stamp| allowed
  /// Frames not newer than this are stale (out of order), unless more than backward_jump_s older.
  std::optional<ros::Time> last_stamp;
  /// A stamp this far behind the last accepted one starts a new timeline instead of being stale
  /// (rosbag play -l, a restarted bag; out-of-order delivery is never a second late).
  double backward_jump_s = 1.0;
};

/// `to - from` in seconds, for any two stamps a message can carry. ros::Time's own difference is a
/// ros::Duration, which throws std::runtime_error for stamps more than 2^31 s (68 years) apart.
double seconds_between(const ros::Time& from, const ros::Time& to);

/// Colour + CameraInfo, common to both sparse inputs: encodings, sizes, calibration, stamps.
/// `sparse_stamp` is the sparse message's stamp.
FrameInput frame_from_colour(const sensor_msgs::Image& colour, const sensor_msgs::CameraInfo& info,
                             const ros::Time& sparse_stamp, const FrameChecks& checks);

/// A frame with a registered sparse depth image (same size as the colour image).
FrameInput frame_from_sparse_image(const sensor_msgs::Image& colour, const sensor_msgs::CameraInfo& info,
                                   const sensor_msgs::Image& sparse, const FrameChecks& checks);

/// A frame with sparse points [N,3] mm already in the camera's optical frame (cloud_conversions.h).
FrameInput frame_from_sparse_points(const sensor_msgs::Image& colour, const sensor_msgs::CameraInfo& info,
                                    const ros::Time& cloud_stamp, torch::Tensor points_mm, const FrameChecks& checks);

}  // namespace endoddc_ros
