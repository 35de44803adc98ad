// The nodelet's configuration: config/endoddc.yaml, read through the core's one options schema
// (io/options_document.h: unknown keys, wrong types and bad values are errors naming the key), so
// the nodelet, the tools and the trainer share one format. The pipeline's own options sit under
// `pipeline:`. ROS-free, so the schema is tested without a master.
#pragma once

#include <cstdint>
#include <string>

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

}  // namespace endoddc_ros
