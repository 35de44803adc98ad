// Bags of synthetic endoscope sequences (endoddc_synth_bag): what a recording of the robot's
// camera and depth sensor looks like, with the ground truth a real recording lacks.
//
// One temporally coherent camera path through a rendered colon (synthetic::synthetic_sequence_options,
// the frames endoddc_synth --sequence writes), stamped at the sequence's frame rate from
// `start_s`. Per frame, all with the colour image's stamp:
//   colour      sensor_msgs/Image rgb8, frame `camera_frame`
//   camera_info the pinhole intrinsics (plumb_bob, zero distortion)
//   sparse      `points` samples drawn uniformly from the GT (seeded per frame), as a registered
//               depth image (32FC1 metres, NaN = none, or 16UC1 mm, 0 = none)
//   cloud       the same samples as a PointCloud2 (x, y, z float32 metres) in `tof_frame`, a ToF
//               sensor mounted beside the camera; /tf_static holds camera -> tof once at start_s
//   ground truth the rendered depth (32FC1 metres, NaN = invalid, or 16UC1 mm)
#pragma once

#include <cstdint>
#include <functional>
#include <string>

#include <geometry_msgs/TransformStamped.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/PointCloud2.h>
#include <torch/torch.h>

#include "endoddc/synthetic/synthetic_colon_dataset.h"
#include "endoddc/synthetic/synthetic_writer.h"
#include "endoddc_ros/bag_topics.h"
#include "endoddc_ros/image_conversions.h"

namespace endoddc_ros {

/// Where the ToF sensor sits: `offset_m` along the camera's x axis, turned `yaw_rad` about its z axis.
struct TofMount {
  std::string camera_frame = "camera_optical_frame";
  std::string tof_frame = "tof";
  double offset_m = 0.005;
  double yaw_rad = 1.5707963267948966;
};

/// camera_frame -> tof_frame (the transform that moves tof points into the camera's frame).
geometry_msgs::TransformStamped tof_transform(const TofMount& mount, const ros::Time& stamp);

/// One frame's messages.
struct SyntheticFrameMessages {
  sensor_msgs::Image colour, sparse, ground_truth;
  sensor_msgs::CameraInfo info;
  sensor_msgs::PointCloud2 cloud;
};

/// The messages of a frame: rgb [H,W,3] uint8, sparse and GT [H,W] float mm (0 = none), K.
SyntheticFrameMessages frame_messages(const torch::Tensor& rgb, const torch::Tensor& sparse_mm,
                                      const torch::Tensor& gt_mm, const endoddc::data::Intrinsics& K,
                                      const ros::Time& stamp, const TofMount& mount, DepthEncoding sparse_encoding,
                                      DepthEncoding gt_encoding);

/// Frame `index` of a rendered sequence as messages stamped `stamp`, its `points` samples drawn as
/// the evaluator draws them (Rng(mix_seed(sparse_seed, index)), EvaluatorOptions): evaluating the
/// messages' own samples equals evaluating the sequence with --points and that seed.
SyntheticFrameMessages sequence_frame_messages(const endoddc::synthetic::SyntheticColonDataset& sequence, int64_t index,
                                               int64_t points, uint64_t sparse_seed, const ros::Time& stamp,
                                               const TofMount& mount, DepthEncoding sparse_encoding,
                                               DepthEncoding gt_encoding);

struct SyntheticBagOptions {
  std::string out_file;
  /// The sequence: frames, seed, size, frame_rate_hz, settings, sequence_step_mm (out_dir unused).
  endoddc::synthetic::SynthWriterOptions sequence;
  int64_t points = 500;        ///< sparse samples per frame
  uint64_t sparse_seed = 43;   ///< of the per-frame sampling
  double start_s = 1.0;        ///< stamp of the first frame (ROS time 0 means "unset")
  DepthEncoding sparse_encoding = DepthEncoding::kMetres32;
  DepthEncoding gt_encoding = DepthEncoding::kMetres32;
  BagTopics topics;
  TofMount mount;

  /// Throws endoddc::io::ConfigError naming the field.
  void validate() const;
};

struct SyntheticBagReport {
  int64_t frames = 0;
  double duration_s = 0.0;
  uint64_t bytes = 0;
};

/// Writes the bag (LZ4-compressed chunks). Throws io::ConfigError for bad options,
/// rosbag::BagException for a file it cannot write.
SyntheticBagReport write_synthetic_bag(const SyntheticBagOptions& options,
                                       const std::function<void(int64_t, int64_t)>& progress = {});

}  // namespace endoddc_ros
