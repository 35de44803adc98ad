// endoddc/DepthCompletionNodelet (plugin endoddc/depth_completion): endoscope colour + sparse depth
// in, dense metric depth, a coloured cloud, ~stats and /diagnostics out (DESIGN.md §5).
//
// A thin layer over CompletionPipeline. Callbacks only convert and validate (frame_input.h) and put
// the frame into a one-place slot; one worker thread completes the latest frame and publishes (the
// newest frame wins, replaced frames are counted as drops, nothing queues). Inputs are subscribed
// only while some output has a subscriber. A bad frame is dropped with a throttled warning; a bad
// configuration makes onInit throw, so the nodelet fails to load with the reason.
#pragma once

#include <atomic>
#include <deque>

#include <boost/thread/recursive_mutex.hpp>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include <diagnostic_updater/diagnostic_updater.h>
#include <dynamic_reconfigure/server.h>
#include <endoddc/EndoddcConfig.h>
#include <image_transport/image_transport.h>
#include <image_transport/subscriber_filter.h>
#include <message_filters/subscriber.h>
#include <message_filters/sync_policies/approximate_time.h>
#include <message_filters/sync_policies/exact_time.h>
#include <message_filters/synchronizer.h>
#include <nodelet/nodelet.h>
#include <ros/ros.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/PointCloud2.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/message_filter.h>
#include <tf2_ros/transform_listener.h>

#include "endoddc/pipeline/completion_pipeline.h"
#include "endoddc/pipeline/latest_frame_slot.h"
#include "endoddc/pipeline/self_check.h"
#include "endoddc_ros/completion_stats.h"
#include "endoddc_ros/frame_input.h"
#include "endoddc_ros/nodelet_options.h"

namespace endoddc_ros {

class DepthCompletionNodelet : public nodelet::Nodelet {
 public:
  ~DepthCompletionNodelet() override;

 private:
  using Image = sensor_msgs::Image;
  using Info = sensor_msgs::CameraInfo;
  using Cloud = sensor_msgs::PointCloud2;
  using CloudConstPtr = sensor_msgs::PointCloud2ConstPtr;
  template <typename Policy>
  using Sync = message_filters::Synchronizer<Policy>;
  using ApproxImage = message_filters::sync_policies::ApproximateTime<Image, Info, Image>;
  using ExactImage = message_filters::sync_policies::ExactTime<Image, Info, Image>;
  using ApproxCloud = message_filters::sync_policies::ApproximateTime<Image, Info, Cloud>;
  using ExactCloud = message_filters::sync_policies::ExactTime<Image, Info, Cloud>;

  void onInit() override;
  NodeletOptions read_options();
  void create_pipeline();
  void update_subscriptions();
  void subscribe();
  void unsubscribe();
  void on_sparse_image(const sensor_msgs::ImageConstPtr& colour, const sensor_msgs::CameraInfoConstPtr& info,
                       const sensor_msgs::ImageConstPtr& sparse);
  void on_sparse_cloud(const sensor_msgs::ImageConstPtr& colour, const sensor_msgs::CameraInfoConstPtr& info,
                       const sensor_msgs::PointCloud2ConstPtr& cloud);
  void on_camera_info(const sensor_msgs::CameraInfoConstPtr& info);  ///< the cloud filter's target frame
  std::string camera_frame();
  void accept(FrameInput frame);
  void reject(const std::string& why);
  FrameChecks frame_checks();
  void work();
  void publish(const FrameInput& frame, const endoddc::pipeline::CompletionResult& result);
  void produce_diagnostics(diagnostic_updater::DiagnosticStatusWrapper& status);
  void on_reconfigure(endoddc::EndoddcConfig& config, uint32_t level);

  NodeletOptions options_;
  std::unique_ptr<endoddc::pipeline::CompletionPipeline> pipeline_;
  std::string device_name_;

  // Outputs.
  std::unique_ptr<image_transport::ImageTransport> transport_;
  image_transport::CameraPublisher depth_pub_;
  image_transport::Publisher depth_mm_pub_;
  ros::Publisher cloud_pub_, stats_pub_;
  std::unique_ptr<diagnostic_updater::Updater> updater_;
  ros::WallTimer diagnostics_timer_;
  std::unique_ptr<dynamic_reconfigure::Server<endoddc::EndoddcConfig>> reconfigure_;
  boost::recursive_mutex reconfigure_mutex_;

  // Inputs (each filter is declared after what it reads, the synchronisers last: they go first).
  // tf2 only for the point-cloud input.
  std::unique_ptr<tf2_ros::Buffer> tf_buffer_;
  std::unique_ptr<tf2_ros::TransformListener> tf_listener_;
  std::mutex camera_frame_mutex_;
  std::string camera_frame_;  ///< the CameraInfo's frame: the cloud filter's target
  std::mutex subscription_mutex_;
  std::atomic<bool> ready_{false};  ///< onInit finished: connection callbacks may subscribe
  std::atomic<bool> subscribed_{false};  ///< written under subscription_mutex_, read by diagnostics
  image_transport::SubscriberFilter colour_sub_, sparse_image_sub_;
  message_filters::Subscriber<Info> info_sub_;
  message_filters::Subscriber<Cloud> sparse_cloud_sub_;
  std::unique_ptr<tf2_ros::MessageFilter<Cloud>> cloud_tf_filter_;
  std::unique_ptr<Sync<ApproxImage>> approx_image_sync_;
  std::unique_ptr<Sync<ExactImage>> exact_image_sync_;
  std::unique_ptr<Sync<ApproxCloud>> approx_cloud_sync_;
  std::unique_ptr<Sync<ExactCloud>> exact_cloud_sync_;

  // The worker and what it shares with the callbacks and diagnostics (guarded by state_mutex_).
  endoddc::pipeline::LatestFrameSlot<FrameInput> slot_;
  std::thread worker_;
  std::atomic<bool> busy_{false};  ///< the worker is completing a frame
  mutable std::mutex state_mutex_;
  OutputOptions output_;  ///< the runtime-safe part, changed by dynamic_reconfigure
  std::string graph_text_;     ///< CompletionPipeline::graph_status after the last frame
  FrameCounters counters_;
  std::optional<ros::Time> last_stamp_;
  std::optional<endoddc::pipeline::SelfCheckMonitor> monitor_;
  std::optional<endoddc::pipeline::CompletionResult> last_result_;
  std::deque<double> recent_latency_ms_;  ///< the last kLatencyWindow frames (the newest last), for the median
  ros::WallTime last_completed_;
  ros::WallTime rate_window_start_;
  uint64_t rate_window_frames_ = 0;
  double rate_hz_ = 0.0;
};

}  // namespace endoddc_ros
