#include "depth_completion_nodelet.h"

#include <chrono>
#include <cmath>
#include <stdexcept>

#include <boost/bind/bind.hpp>
#include <pcl_conversions/pcl_conversions.h>
#include <pluginlib/class_list_macros.hpp>
#include <ros/package.h>
#include <tf2/exceptions.h>

#include "endoddc/eval/latency_stats.h"
#include "endoddc/io/config_error.h"
#include "endoddc/pipeline/input_error.h"
#include "endoddc_ros/cloud_conversions.h"
#include "endoddc_ros/conversion_error.h"
#include "endoddc_ros/image_conversions.h"

namespace endoddc_ros {
namespace {

constexpr double kWarnThrottleS = 5.0;
// diagnostics.warn_latency_ms is compared with the median over this many recent frames: one slow
// frame (a capture, a page fault) is not a high latency.
constexpr size_t kLatencyWindow = 30;

}  // namespace

DepthCompletionNodelet::~DepthCompletionNodelet() {
  // The worker finishes the frame in flight (publishing is safe until the publishers go), then stops.
  if (busy_) NODELET_INFO("unloading while a frame is in flight: finishing it first");
  slot_.close();
  if (worker_.joinable()) worker_.join();
}

NodeletOptions DepthCompletionNodelet::read_options() {
  namespace p = ros_parameter;
  ros::NodeHandle& pnh = getPrivateNodeHandle();
  std::string config_file;
  pnh.param<std::string>(p::kConfigFile, config_file, "");
  NodeletOptions options = config_file.empty() ? NodeletOptions{} : load_nodelet_options(config_file);
  // Single parameters override the file's keys; an absent (or empty) one keeps them.
  auto override_string = [&](const char* name, std::string& field) {
    std::string value;
    if (pnh.getParam(name, value) && !value.empty()) field = value;
  };
  override_string(p::kWeights, options.pipeline.weights);
  override_string(p::kModel, options.pipeline.model);
  override_string(p::kDevice, options.pipeline.device);
  std::string sparse_input;
  if (pnh.getParam(p::kSparseInput, sparse_input) && !sparse_input.empty()) {
    options.sparse_input = parse_sparse_input(sparse_input);
  }
  bool flag = false;
  if (pnh.getParam(p::kAllowCpuFallback, flag)) options.pipeline.allow_cpu_fallback = flag;
  if (pnh.getParam(p::kSyncExact, flag)) options.sync.exact = flag;
  // The output options may also come one by one (the names of dynamic_reconfigure's knobs).
  if (pnh.getParam(p::kCloud, flag)) options.output.cloud = flag;
  if (pnh.getParam(p::kDepthMm, flag)) options.output.depth_mm = flag;
  if (pnh.getParam(p::kCloudOrganized, flag)) options.output.cloud_organized = flag;
  int stride = 0;
  if (pnh.getParam(p::kCloudStride, stride)) options.output.cloud_stride = stride;
  pnh.getParam(p::kClipMinM, options.output.clip_min_m);
  pnh.getParam(p::kClipMaxM, options.output.clip_max_m);
  try {
    options.pipeline.weights = resolve_weights_path(options.pipeline.weights, ros::package::getPath);
    options.validate();
  } catch (const endoddc::io::ConfigError& e) {
    throw endoddc::io::ConfigError((config_file.empty() ? std::string("parameters") : config_file) + ": " + e.what());
  }
  return options;
}

void DepthCompletionNodelet::create_pipeline() {
  const auto& p = options_.pipeline;
  pipeline_ = std::make_unique<endoddc::pipeline::CompletionPipeline>(p);
  if (!pipeline_->cpu_fallback().empty()) {
    NODELET_WARN("%s: running on the CPU in fp32 (allow_cpu_fallback)", pipeline_->cpu_fallback().c_str());
  }
  device_name_ = pipeline_->device().str();
  monitor_.emplace(p.self_check.warn_after_frames);
  graph_text_ = pipeline_->graph_status();
  NODELET_INFO("model %s on %s (%s), network %lldx%lld, diffusion %s, self-check %s", pipeline_->model_name().c_str(),
               device_name_.c_str(), pipeline_->options().precision.c_str(),
               static_cast<long long>(pipeline_->network_width()), static_cast<long long>(pipeline_->network_height()),
               pipeline_->sampling_status().in_use.c_str(), p.self_check.enabled ? "on" : "off");
}

void DepthCompletionNodelet::onInit() {
  ros::NodeHandle& nh = getNodeHandle();
  ros::NodeHandle& pnh = getPrivateNodeHandle();
  try {
    options_ = read_options();
    create_pipeline();
  } catch (const std::exception& e) {
    NODELET_FATAL("cannot start: %s", e.what());
    throw;  // the nodelet fails to load, with the reason above
  }
  output_ = options_.output;

  transport_ = std::make_unique<image_transport::ImageTransport>(nh);
  auto image_status = [this](const image_transport::SingleSubscriberPublisher&) { update_subscriptions(); };
  auto status = [this](const ros::SingleSubscriberPublisher&) { update_subscriptions(); };
  depth_pub_ = transport_->advertiseCamera("dense_depth/image_rect", 1, image_status, image_status, status, status);
  depth_mm_pub_ = transport_->advertise("dense_depth/image_rect_mm", 1, image_status, image_status);
  cloud_pub_ = nh.advertise<Cloud>("dense_depth/points", 1, status, status);
  stats_pub_ = pnh.advertise<endoddc::CompletionStats>("stats", 10, status, status);

  const auto queue = static_cast<uint32_t>(options_.sync.queue_size);
  using namespace boost::placeholders;
  if (options_.sparse_input == SparseInput::kImage) {
    if (options_.sync.exact) {
      exact_image_sync_ = std::make_unique<Sync<ExactImage>>(ExactImage(queue), colour_sub_, info_sub_, sparse_image_sub_);
      exact_image_sync_->registerCallback(boost::bind(&DepthCompletionNodelet::on_sparse_image, this, _1, _2, _3));
    } else {
      approx_image_sync_ = std::make_unique<Sync<ApproxImage>>(ApproxImage(queue), colour_sub_, info_sub_, sparse_image_sub_);
      approx_image_sync_->registerCallback(boost::bind(&DepthCompletionNodelet::on_sparse_image, this, _1, _2, _3));
    }
  } else {
    // Clouds wait in tf2's message filter until their transform into the camera's frame is known
    // (no callback blocks on a lookup); its target is the CameraInfo's frame, taken from the
    // stream. The listener exists only for this input.
    tf_buffer_ = std::make_unique<tf2_ros::Buffer>();
    tf_listener_ = std::make_unique<tf2_ros::TransformListener>(*tf_buffer_, nh);
    cloud_tf_filter_ = std::make_unique<tf2_ros::MessageFilter<Cloud>>(sparse_cloud_sub_, *tf_buffer_, "", queue, nh);
    cloud_tf_filter_->registerFailureCallback(
        [this](const CloudConstPtr& cloud, tf2_ros::filter_failure_reasons::FilterFailureReason reason) {
          reject("no transform from the sparse cloud's frame '" + cloud->header.frame_id + "' to '" + camera_frame() +
                 "' at its stamp " + std::to_string(cloud->header.stamp.toSec()) + " (" +
                 (reason == tf2_ros::filter_failure_reasons::EmptyFrameID ? "empty frame_id" :
                  reason == tf2_ros::filter_failure_reasons::OutTheBack ? "older than the transforms tf2 keeps" :
                  "it did not arrive while newer clouds queued") + ")");
        });
    info_sub_.registerCallback(boost::bind(&DepthCompletionNodelet::on_camera_info, this, _1));
    if (options_.sync.exact) {
      exact_cloud_sync_ = std::make_unique<Sync<ExactCloud>>(ExactCloud(queue), colour_sub_, info_sub_, *cloud_tf_filter_);
      exact_cloud_sync_->registerCallback(boost::bind(&DepthCompletionNodelet::on_sparse_cloud, this, _1, _2, _3));
    } else {
      approx_cloud_sync_ = std::make_unique<Sync<ApproxCloud>>(ApproxCloud(queue), colour_sub_, info_sub_, *cloud_tf_filter_);
      approx_cloud_sync_->registerCallback(boost::bind(&DepthCompletionNodelet::on_sparse_cloud, this, _1, _2, _3));
    }
  }

  updater_ = std::make_unique<diagnostic_updater::Updater>(nh, pnh, getName());
  updater_->setHardwareID(device_name_);
  updater_->add("depth completion", this, &DepthCompletionNodelet::produce_diagnostics);
  diagnostics_timer_ = nh.createWallTimer(ros::WallDuration(1.0), [this](const ros::WallTimerEvent&) { updater_->update(); });

  reconfigure_ = std::make_unique<dynamic_reconfigure::Server<endoddc::EndoddcConfig>>(reconfigure_mutex_, pnh);
  endoddc::EndoddcConfig initial;
  initial.cloud = output_.cloud;
  initial.depth_mm = output_.depth_mm;
  initial.cloud_stride = static_cast<int>(output_.cloud_stride);
  initial.clip_min_m = output_.clip_min_m;
  initial.clip_max_m = output_.clip_max_m;
  initial.sampling_steps = 0;
  initial.timestep_spacing = "";
  initial.start_step = -1;
  reconfigure_->updateConfig(initial);
  reconfigure_->setCallback(boost::bind(&DepthCompletionNodelet::on_reconfigure, this, _1, _2));

  last_completed_ = rate_window_start_ = ros::WallTime::now();
  worker_ = std::thread(&DepthCompletionNodelet::work, this);
  ready_ = true;
  update_subscriptions();
}

// --- inputs ----------------------------------------------------------------------------------------

void DepthCompletionNodelet::update_subscriptions() {
  if (!ready_) return;  // a connection during onInit; onInit itself decides at its end
  std::lock_guard<std::mutex> lock(subscription_mutex_);
  const bool wanted = depth_pub_.getNumSubscribers() > 0 || depth_mm_pub_.getNumSubscribers() > 0 ||
                      cloud_pub_.getNumSubscribers() > 0 || stats_pub_.getNumSubscribers() > 0;
  if (wanted && !subscribed_) {
    subscribe();
  } else if (!wanted && subscribed_) {
    unsubscribe();
  }
}

void DepthCompletionNodelet::subscribe() {
  ros::NodeHandle& nh = getNodeHandle();
  const auto queue = static_cast<uint32_t>(options_.sync.queue_size);
  // One transport hint per image input (~image_transport, ~depth_image_transport): a compressed
  // colour stream and a raw (or compressedDepth) depth stream are the usual pair.
  const image_transport::TransportHints colour_hints("raw", ros::TransportHints(), getPrivateNodeHandle(),
                                                     ros_parameter::kImageTransport);
  const image_transport::TransportHints depth_hints("raw", ros::TransportHints(), getPrivateNodeHandle(),
                                                    ros_parameter::kDepthImageTransport);
  colour_sub_.subscribe(*transport_, "rgb/image_rect_color", queue, colour_hints);
  info_sub_.subscribe(nh, "rgb/camera_info", queue);
  if (options_.sparse_input == SparseInput::kImage) {
    sparse_image_sub_.subscribe(*transport_, "sparse_depth/image_rect", queue, depth_hints);
  } else {
    sparse_cloud_sub_.subscribe(nh, "sparse_points", queue);
  }
  subscribed_ = true;
  NODELET_INFO("an output has a subscriber: subscribing to %s, %s and %s", colour_sub_.getTopic().c_str(),
               info_sub_.getTopic().c_str(),
               options_.sparse_input == SparseInput::kImage ? sparse_image_sub_.getTopic().c_str()
                                                            : sparse_cloud_sub_.getTopic().c_str());
}

void DepthCompletionNodelet::unsubscribe() {
  colour_sub_.unsubscribe();
  info_sub_.unsubscribe();
  sparse_image_sub_.unsubscribe();
  sparse_cloud_sub_.unsubscribe();
  subscribed_ = false;
  NODELET_INFO("no output has a subscriber: unsubscribed from the inputs (lazy)");
}

FrameChecks DepthCompletionNodelet::frame_checks() {
  std::lock_guard<std::mutex> lock(state_mutex_);
  ++counters_.received;
  FrameChecks checks;
  checks.max_stamp_skew_s = options_.sync.max_stamp_skew_s;
  checks.last_stamp = last_stamp_;
  return checks;
}

void DepthCompletionNodelet::on_sparse_image(const sensor_msgs::ImageConstPtr& colour,
                                             const sensor_msgs::CameraInfoConstPtr& info,
                                             const sensor_msgs::ImageConstPtr& sparse) {
  try {
    accept(frame_from_sparse_image(*colour, *info, *sparse, frame_checks()));
  } catch (const std::exception& e) {
    reject(e.what());
  }
}

void DepthCompletionNodelet::on_sparse_cloud(const sensor_msgs::ImageConstPtr& colour,
                                             const sensor_msgs::CameraInfoConstPtr& info,
                                             const sensor_msgs::PointCloud2ConstPtr& cloud) {
  try {
    const auto checks = frame_checks();
    // The filter let the cloud through once this transform was known: no waiting here. At the
    // cloud's stamp, when its points were measured.
    geometry_msgs::TransformStamped camera_from_cloud;
    try {
      camera_from_cloud = tf_buffer_->lookupTransform(colour->header.frame_id, cloud->header.frame_id,
                                                      cloud->header.stamp);
    } catch (const tf2::TransformException& e) {
      throw ConversionError("no transform from the sparse cloud's frame '" + cloud->header.frame_id + "' to '" +
                            colour->header.frame_id + "' at the cloud's stamp: " + e.what());
    }
    accept(frame_from_sparse_points(*colour, *info, cloud->header.stamp, points_mm_from_cloud(*cloud, camera_from_cloud),
                                    checks));
  } catch (const std::exception& e) {
    reject(e.what());
  }
}

void DepthCompletionNodelet::on_camera_info(const sensor_msgs::CameraInfoConstPtr& info) {
  std::lock_guard<std::mutex> lock(camera_frame_mutex_);
  if (info->header.frame_id == camera_frame_ || info->header.frame_id.empty()) return;
  camera_frame_ = info->header.frame_id;
  cloud_tf_filter_->setTargetFrame(camera_frame_);
}

std::string DepthCompletionNodelet::camera_frame() {
  std::lock_guard<std::mutex> lock(camera_frame_mutex_);
  return camera_frame_;
}

void DepthCompletionNodelet::accept(FrameInput frame) {
  {
    std::lock_guard<std::mutex> lock(state_mutex_);
    if (frame.stamps_jumped_back && last_stamp_) {
      // One warning per jump: the frames after it are newer than this one again.
      NODELET_WARN("stamps jumped back by %.3f s (a looped or restarted source): the stale-frame rule restarts at %.3f",
                   seconds_between(frame.header.stamp, *last_stamp_), frame.header.stamp.toSec());
      if (tf_buffer_) tf_buffer_->clear();  // its transforms belong to the old timeline
    }
    last_stamp_ = frame.header.stamp;
  }
  slot_.put(std::move(frame));
}

void DepthCompletionNodelet::reject(const std::string& why) {
  {
    std::lock_guard<std::mutex> lock(state_mutex_);
    ++counters_.rejected;
  }
  NODELET_WARN_THROTTLE(kWarnThrottleS, "frame dropped: %s", why.c_str());
}

// --- worker ----------------------------------------------------------------------------------------

void DepthCompletionNodelet::work() {
  while (auto frame = slot_.take()) {
    busy_ = true;
    try {
      const auto result = pipeline_->complete(frame->input);
      publish(*frame, result);
    } catch (const endoddc::pipeline::InputError& e) {
      reject(e.what());
    } catch (const std::exception& e) {
      {
        std::lock_guard<std::mutex> lock(state_mutex_);
        ++counters_.rejected;
      }
      NODELET_ERROR_THROTTLE(kWarnThrottleS, "completion failed, frame dropped: %s", e.what());
    }
    busy_ = false;
  }
}

void DepthCompletionNodelet::publish(const FrameInput& frame, const endoddc::pipeline::CompletionResult& result) {
  OutputOptions output;
  FrameCounters counters;
  int64_t worse_in_a_row = 0;
  const double latency_ms = (ros::WallTime::now() - frame.received).toSec() * 1000.0;
  {
    std::lock_guard<std::mutex> lock(state_mutex_);
    output = output_;
    auto graph_text = pipeline_->graph_status();
    if (graph_text != graph_text_) {
      graph_text_ = std::move(graph_text);
      // Once per change: a capture that failed runs eagerly from then on, and says why.
      NODELET_INFO("CUDA graphs: %s", graph_text_.c_str());
    }
    monitor_->add(result.self_check);
    worse_in_a_row = monitor_->worse_in_a_row();
    ++counters_.processed;
    counters_.dropped = slot_.dropped();
    counters = counters_;
    last_result_ = result;
    recent_latency_ms_.push_back(latency_ms);
    if (recent_latency_ms_.size() > kLatencyWindow) recent_latency_ms_.pop_front();
    last_completed_ = ros::WallTime::now();
    ++rate_window_frames_;
  }
  const auto valid = within_clip(result.depth_mm, result.valid, output.clip_min_m, output.clip_max_m);
  if (depth_pub_.getNumSubscribers() > 0) {
    depth_pub_.publish(depth_image_from_mm(result.depth_mm, valid, frame.header, DepthEncoding::kMetres32),
                       depth_camera_info(frame.info, frame.header));
  }
  if (output.depth_mm && depth_mm_pub_.getNumSubscribers() > 0) {
    depth_mm_pub_.publish(depth_image_from_mm(result.depth_mm, valid, frame.header, DepthEncoding::kMillimetres16));
  }
  if (output.cloud && cloud_pub_.getNumSubscribers() > 0) {
    CloudOptions cloud_options;
    cloud_options.stride = output.cloud_stride;
    cloud_options.organized = output.cloud_organized;
    auto message = boost::make_shared<sensor_msgs::PointCloud2>();
    pcl::toROSMsg(dense_cloud(result.depth_mm, valid, frame.colour, frame.input.K, frame.header, cloud_options), *message);
    cloud_pub_.publish(message);
  }
  if (stats_pub_.getNumSubscribers() > 0) {
    stats_pub_.publish(make_completion_stats(result, frame.header, device_name_, pipeline_->model_name(), latency_ms,
                                             counters, worse_in_a_row));
  }
  if (result.self_check.fallback_used) {
    NODELET_WARN_THROTTLE(kWarnThrottleS, "self-check: the network was worse than nearest fill; published the fallback");
  }
}

// --- diagnostics and reconfiguration ---------------------------------------------------------------

void DepthCompletionNodelet::produce_diagnostics(diagnostic_updater::DiagnosticStatusWrapper& status) {
  std::lock_guard<std::mutex> lock(state_mutex_);
  const auto now = ros::WallTime::now();
  const double window_s = (now - rate_window_start_).toSec();
  if (window_s >= 1.0) {
    rate_hz_ = static_cast<double>(rate_window_frames_) / window_s;
    rate_window_frames_ = 0;
    rate_window_start_ = now;
  }
  const auto& d = options_.diagnostics;
  const uint64_t lost = slot_.dropped() + counters_.rejected;
  const double drop_ratio = counters_.received > 0 ? static_cast<double>(lost) / static_cast<double>(counters_.received) : 0.0;
  status.summary(diagnostic_msgs::DiagnosticStatus::OK, "completing");
  if (!subscribed_) status.summary(diagnostic_msgs::DiagnosticStatus::OK, "idle: no output has a subscriber");
  if (last_result_) {
    const double median_ms = endoddc::eval::nearest_rank_percentile({recent_latency_ms_.begin(), recent_latency_ms_.end()}, 50.0);
    status.add("latency_median_ms", median_ms);
    if (median_ms > d.warn_latency_ms) status.mergeSummary(diagnostic_msgs::DiagnosticStatus::WARN, "latency high");
    if (last_result_->residual.median_abs_mm > d.warn_residual_mm) {
      status.mergeSummary(diagnostic_msgs::DiagnosticStatus::WARN, "large residual at the sparse samples");
    }
    if (monitor_->warning()) {
      status.mergeSummary(diagnostic_msgs::DiagnosticStatus::WARN,
                          "self-check: network worse than nearest fill for " +
                              std::to_string(monitor_->worse_in_a_row()) + " frames in a row");
    }
    if (last_result_->self_check.fallback_used) {
      status.mergeSummary(diagnostic_msgs::DiagnosticStatus::WARN, "publishing the nearest-fill fallback");
    }
  }
  if (counters_.received > 10 && drop_ratio > d.warn_drop_ratio) {
    status.mergeSummary(diagnostic_msgs::DiagnosticStatus::WARN, "many frames dropped");
  }
  if (subscribed_ && counters_.received > 0 && (now - last_completed_).toSec() > d.stale_after_s) {
    status.mergeSummary(diagnostic_msgs::DiagnosticStatus::ERROR, "no frame completed recently");
  }
  status.add("device", device_name_);
  status.add("model", pipeline_->model_name());
  status.add("diffusion", pipeline_->sampling_status().in_use);
  status.add("cuda_graphs", graph_text_);
  status.add("rate_hz", rate_hz_);
  status.add("latency_ms", recent_latency_ms_.empty() ? 0.0 : recent_latency_ms_.back());
  status.add("frames_received", counters_.received);
  status.add("frames_processed", counters_.processed);
  status.add("frames_dropped", slot_.dropped());
  status.add("frames_rejected", counters_.rejected);
  if (last_result_) {
    status.add("sparse_residual_median_mm", last_result_->residual.median_abs_mm);
    status.add("self_check_model_mae_mm", last_result_->self_check.model_mae_mm);
    status.add("self_check_nearest_mae_mm", last_result_->self_check.nearest_mae_mm);
  }
  status.add("self_check_worse_in_a_row", monitor_->worse_in_a_row());
  status.add("fallback_frames", monitor_->fallback_frames());
}

void DepthCompletionNodelet::on_reconfigure(endoddc::EndoddcConfig& config, uint32_t) {
  std::lock_guard<std::mutex> lock(state_mutex_);
  if (!(config.clip_min_m < config.clip_max_m)) {
    NODELET_WARN("reconfigure: clip_min_m must be below clip_max_m; keeping [%g, %g] m", output_.clip_min_m,
                 output_.clip_max_m);
    config.clip_min_m = output_.clip_min_m;
    config.clip_max_m = output_.clip_max_m;
  }
  output_.cloud = config.cloud;
  output_.depth_mm = config.depth_mm;
  output_.cloud_stride = config.cloud_stride;
  output_.clip_min_m = config.clip_min_m;
  output_.clip_max_m = config.clip_max_m;

  // The schedule: the knobs on top of the configuration's. The pipeline checks it at once and
  // switches before its next frame; a rejected one puts the knobs back to the schedule accepted last.
  auto sampling = options_.pipeline.sampling;
  if (config.sampling_steps > 0) sampling.steps = config.sampling_steps;
  if (!config.timestep_spacing.empty()) sampling.spacing = config.timestep_spacing;
  if (config.start_step >= 0) sampling.start_step = config.start_step;
  const auto accepted = pipeline_->sampling_status().sampling;
  if (sampling == accepted) return;  // another knob changed; a new schedule would only drop a captured graph
  try {
    const auto status = pipeline_->request_sampling(sampling);
    if (status.is_trained) {
      NODELET_INFO("diffusion schedule: %s (the one the model was trained with)", status.in_use.c_str());
    } else {
      NODELET_WARN("diffusion schedule: %s; the model was trained with %s and loses accuracy under this "
                   "(README, The diffusion schedule)", status.in_use.c_str(), status.trained.c_str());
    }
  } catch (const std::exception& e) {
    NODELET_WARN("reconfigure: diffusion schedule rejected (%s); keeping the current one", e.what());
    config.sampling_steps = static_cast<int>(accepted.steps);
    config.timestep_spacing = accepted.spacing;
    config.start_step = static_cast<int>(accepted.start_step);
  }
}

}  // namespace endoddc_ros

PLUGINLIB_EXPORT_CLASS(endoddc_ros::DepthCompletionNodelet, nodelet::Nodelet)
