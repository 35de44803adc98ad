// Frames with ground truth straight out of rosbags, for eval::Evaluator (endoddc_evaluate_bag):
// no master, no playback clock, deterministic and as fast as the pipeline.
//
// Each colour image is matched by header stamp (within `time_tolerance_s`) with a CameraInfo, a
// sparse depth message and a ground-truth image, and converted with the nodelet's own code
// (frame_input.h, cloud_conversions.h): what the evaluator completes is what the robot would. The
// sparse topic may be a registered depth image or a PointCloud2 in any frame; a cloud is moved
// into the camera's optical frame with the bag's /tf_static and /tf at the image stamp.
//
// Bags are read one after another, each in bag-time order with bounded buffers: a colour image
// waits for its partners until the bag has moved `window_s` past it, then it is a frame or a skip
// (counted with its reason: no ground truth, no sparse depth, no CameraInfo, or a conversion error).
#pragma once

#include <cstdint>
#include <deque>
#include <map>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <ros/time.h>
#include <sensor_msgs/Image.h>

#include "endoddc/eval/evaluator.h"
#include "endoddc_ros/bag_topics.h"

namespace endoddc_ros {

struct BagSourceOptions {
  std::vector<std::string> bags;
  BagTopics topics;                ///< the sparse topic is topics.sparse_image (an Image or a PointCloud2)
  double gt_scale = 1.0;           ///< multiplies the GT after its encoding's units (16UC1 mm, 32FC1 m) -> mm
  double time_tolerance_s = 0.02;  ///< header stamps within this belong to one frame
  double window_s = 1.0;           ///< bag time a colour image waits for its partners
  int64_t max_frames = 0;          ///< 0 = all
  /// Judge a recorded completion instead of running the pipeline: depth images (32FC1 m, 16UC1 mm)
  /// on `recorded_topic` in these bags (e.g. the nodelet's output recorded during a replay),
  /// matched to the frames by header stamp. Frames without one are skipped (the node dropped them).
  std::vector<std::string> recorded_bags;
  std::string recorded_topic = "/dense_depth/image_rect";
  /// Warnings (a missing topic, with the topics the bag has). Default: stderr.
  std::function<void(const std::string&)> warn;

  /// Throws endoddc::io::ConfigError naming the field.
  void validate() const;
};

/// Frames without a partner, by reason.
struct BagSkipCounts {
  int64_t no_ground_truth = 0;
  int64_t no_sparse = 0;
  int64_t no_camera_info = 0;
  int64_t unusable = 0;  ///< a conversion failed (encoding, size, TF, ...)
  int64_t no_recorded = 0;  ///< no recorded completion for the frame (recorded_bags only)
};

class BagFrameSource : public endoddc::eval::FrameSource {
 public:
  /// Opens every bag (rosbag::BagException for a file that is not a readable bag) and warns about
  /// required topics a bag lacks.
  explicit BagFrameSource(BagSourceOptions options);
  ~BagFrameSource() override;

  std::optional<endoddc::eval::EvalFrame> next() override;
  std::string describe() const override;
  std::vector<Skip> skips() const override { return skips_; }
  std::string recorded_name() const override;
  const BagSkipCounts& skip_counts() const { return counts_; }

 private:
  struct Reader;
  bool open_next_bag();
  /// Turns the oldest waiting colour images of the open bag into frames (ready_) or skips.
  void settle(bool at_end, const ros::Time& bag_now);
  void skip(const std::string& id, const std::string& reason, int64_t BagSkipCounts::*counter);

  BagSourceOptions options_;
  std::map<ros::Time, boost::shared_ptr<const sensor_msgs::Image>> recorded_;
  size_t next_bag_ = 0;
  std::unique_ptr<Reader> reader_;
  std::deque<endoddc::eval::EvalFrame> ready_;
  int64_t yielded_ = 0;
  std::vector<Skip> skips_;
  BagSkipCounts counts_;
};

}  // namespace endoddc_ros
