// The nodelet's configuration: config/endoddc.yaml, read through the core's one options schema
// (io/options_document.h: unknown keys, wrong types and bad values are errors naming the key), so
// the nodelet, the tools and the trainer share one format. The pipeline's own options sit under
// `pipeline:`. ROS-free, so the schema is tested without a master.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "endoddc/io/options_document.h"
#include "endoddc/pipeline/completion_pipeline.h"

namespace endoddc_ros {

/// How sparse depth arrives.
enum class SparseInput {
  kImage,   ///< `sparse_depth/image_rect`: 16UC1 mm or 32FC1 m, registered to the colour camera
  kPoints,  ///< `sparse_points`: PointCloud2 in any frame, moved into the camera's frame with tf2
};
const char* to_string(SparseInput v);
SparseInput parse_sparse_input(const std::string& name);

struct SyncOptions {
  bool exact = false;      ///< ExactTime instead of ApproximateTime
  int64_t queue_size = 5;  ///< per input
  /// Colour and sparse stamps further apart than this are not one frame (dropped, counted).
  double max_stamp_skew_s = 0.05;
};

/// What the nodelet publishes (runtime-safe: also set by dynamic_reconfigure).
struct OutputOptions {
  bool depth_mm = false;      ///< also dense_depth/image_rect_mm (16UC1 mm)
  bool cloud = true;          ///< dense_depth/points (XYZRGB)
  int64_t cloud_stride = 2;   ///< every n-th row and column of the depth
  bool cloud_organized = false;  ///< NaN points kept on a grid instead of skipped
  double clip_min_m = 0.0;    ///< published depth outside [clip_min_m, clip_max_m] is invalid
  double clip_max_m = 0.25;
};

/// Thresholds of /diagnostics.
struct DiagnosticsOptions {
  double warn_latency_ms = 2000.0;   ///< median latency of the last 30 frames above this: WARN
  double warn_drop_ratio = 0.5;      ///< share of received frames dropped or rejected above this: WARN
  double warn_residual_mm = 2.0;     ///< median |dense - sparse| at the sparse samples above this: WARN
  double stale_after_s = 5.0;        ///< subscribed but no frame completed for this long: ERROR
};

struct NodeletOptions {
  endoddc::pipeline::PipelineOptions pipeline = default_pipeline();
  SparseInput sparse_input = SparseInput::kImage;
  SyncOptions sync;
  OutputOptions output;
  DiagnosticsOptions diagnostics;

  /// The nodelet's pipeline defaults: the shipped model, two threads, the self-check on.
  static endoddc::pipeline::PipelineOptions default_pipeline();
  /// Throws endoddc::io::ConfigError naming the key.
  void validate() const;
};

template <typename V>
void visit(V& v, SyncOptions& o) {
  v.field("exact", o.exact);
  v.field("queue_size", o.queue_size);
  v.field("max_stamp_skew_s", o.max_stamp_skew_s);
}
template <typename V>
void visit(V& v, OutputOptions& o) {
  v.field("depth_mm", o.depth_mm);
  v.field("cloud", o.cloud);
  v.field("cloud_stride", o.cloud_stride);
  v.field("cloud_organized", o.cloud_organized);
  v.field("clip_min_m", o.clip_min_m);
  v.field("clip_max_m", o.clip_max_m);
}
template <typename V>
void visit(V& v, DiagnosticsOptions& o) {
  v.field("warn_latency_ms", o.warn_latency_ms);
  v.field("warn_drop_ratio", o.warn_drop_ratio);
  v.field("warn_residual_mm", o.warn_residual_mm);
  v.field("stale_after_s", o.stale_after_s);
}
template <typename V>
void visit(V& v, NodeletOptions& o) {
  visit_child(v, "pipeline", o.pipeline);
  v.enum_field("sparse_input", o.sparse_input, parse_sparse_input);
  visit_child(v, "sync", o.sync);
  visit_child(v, "output", o.output);
  visit_child(v, "diagnostics", o.diagnostics);
}

/// Parses and validates a YAML/JSON document; absent keys keep the defaults above.
NodeletOptions nodelet_options_from_string(const std::string& document, const std::string& source);
/// The same for a file. Throws endoddc::io::ConfigError when it cannot be read.
NodeletOptions load_nodelet_options(const std::string& path);
std::string nodelet_options_to_json(const NodeletOptions& options);

/// The nodelet's private ROS parameters. ~config_file names the document above; the others
/// override its keys one by one (launch/endoddc.launch sets each only when its argument is given),
/// and the transports choose image_transport's plugin per input, as depth_image_proc's do.
namespace ros_parameter {
inline constexpr char kConfigFile[] = "config_file";
inline constexpr char kWeights[] = "weights";            ///< pipeline.weights
inline constexpr char kModel[] = "model";                ///< pipeline.model
inline constexpr char kDevice[] = "device";              ///< pipeline.device
inline constexpr char kAllowCpuFallback[] = "allow_cpu_fallback";  ///< pipeline.allow_cpu_fallback
inline constexpr char kSparseInput[] = "sparse_input";   ///< sparse_input
inline constexpr char kSyncExact[] = "sync/exact";       ///< sync.exact
inline constexpr char kCloud[] = "cloud";                ///< output.* (also dynamic_reconfigure's knobs)
inline constexpr char kDepthMm[] = "depth_mm";
inline constexpr char kCloudOrganized[] = "cloud_organized";
inline constexpr char kCloudStride[] = "cloud_stride";
inline constexpr char kClipMinM[] = "clip_min_m";
inline constexpr char kClipMaxM[] = "clip_max_m";
inline constexpr char kImageTransport[] = "image_transport";        ///< the colour image's (default raw)
inline constexpr char kDepthImageTransport[] = "depth_image_transport";  ///< the sparse depth image's
}  // namespace ros_parameter
/// Every name of ros_parameter, in its order (the README's parameter table is checked against it).
const std::vector<std::string>& nodelet_ros_parameter_names();

/// The weights file as the nodelet opens it. Absolute paths are kept; `package://<pkg>/<path>` and
/// `$(find <pkg>)/<path>` are resolved with `package_path` (ros::package::getPath in the nodelet:
/// "" for an unknown package); "" stays "" (the shipped model or ~model). A relative path throws
/// io::ConfigError saying why: the nodelet runs in its manager's working directory (ROS_HOME under
/// roslaunch), not the user's, so a relative file would be looked for in the wrong place.
std::string resolve_weights_path(const std::string& path,
                                 const std::function<std::string(const std::string&)>& package_path);

}  // namespace endoddc_ros
