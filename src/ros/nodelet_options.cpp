#include "endoddc_ros/nodelet_options.h"

#include <regex>

#include "endoddc/io/config_error.h"

namespace endoddc_ros {

const char* to_string(SparseInput v) { return v == SparseInput::kPoints ? "points" : "image"; }

SparseInput parse_sparse_input(const std::string& name) {
  if (name == "image") return SparseInput::kImage;
  if (name == "points") return SparseInput::kPoints;
  throw endoddc::io::ConfigError("unknown sparse_input '" + name + "' (known: image, points)");
}

endoddc::pipeline::PipelineOptions NodeletOptions::default_pipeline() {
  endoddc::pipeline::PipelineOptions p;
  p.threads = 2;  // libtorch's default pool slows small networks on shared cores (DESIGN.md §1)
  p.self_check.enabled = true;
  return p;
}

void NodeletOptions::validate() const {
  auto fail = [](const std::string& what) { throw endoddc::io::ConfigError("nodelet option " + what); };
  try {
    pipeline.validate();
  } catch (const endoddc::io::ConfigError& e) {
    throw endoddc::io::ConfigError(std::string("pipeline: ") + e.what());
  }
  if (sync.queue_size < 1) fail("'sync.queue_size' must be >= 1");
  if (!(sync.max_stamp_skew_s >= 0.0)) fail("'sync.max_stamp_skew_s' must be >= 0");
  if (output.cloud_stride < 1) fail("'output.cloud_stride' must be >= 1");
  if (!(output.clip_min_m >= 0.0 && output.clip_min_m < output.clip_max_m)) {
    fail("'output.clip_min_m' and 'output.clip_max_m' must satisfy 0 <= min < max");
  }
  if (!(diagnostics.warn_latency_ms > 0.0)) fail("'diagnostics.warn_latency_ms' must be > 0");
  if (!(diagnostics.warn_drop_ratio >= 0.0 && diagnostics.warn_drop_ratio <= 1.0)) {
    fail("'diagnostics.warn_drop_ratio' must be in [0, 1]");
  }
  if (!(diagnostics.warn_residual_mm > 0.0)) fail("'diagnostics.warn_residual_mm' must be > 0");
  if (!(diagnostics.stale_after_s > 0.0)) fail("'diagnostics.stale_after_s' must be > 0");
}

NodeletOptions nodelet_options_from_string(const std::string& document, const std::string& source) {
  NodeletOptions options;
  endoddc::io::read_options(endoddc::io::parse_options_document(document, source), source, "nodelet option", options);
  try {
    options.validate();
  } catch (const endoddc::io::ConfigError& e) {
    throw endoddc::io::ConfigError(source + ": " + e.what());
  }
  return options;
}

NodeletOptions load_nodelet_options(const std::string& path) {
  return nodelet_options_from_string(endoddc::io::read_options_file(path), path);
}

std::string nodelet_options_to_json(const NodeletOptions& options) {
  return endoddc::io::write_options(options).dump();
}

const std::vector<std::string>& nodelet_ros_parameter_names() {
  namespace p = ros_parameter;
  static const std::vector<std::string> names = {
      p::kConfigFile, p::kWeights,  p::kModel,           p::kDevice,       p::kAllowCpuFallback,
      p::kSparseInput, p::kSyncExact, p::kCloud,         p::kDepthMm,      p::kCloudOrganized,
      p::kCloudStride, p::kClipMinM,  p::kClipMaxM,      p::kImageTransport, p::kDepthImageTransport};
  return names;
}

std::string resolve_weights_path(const std::string& path,
                                 const std::function<std::string(const std::string&)>& package_path) {
  if (path.empty() || path.front() == '/') return path;
  // package://<pkg>/<path> (as URDF and rviz write it) and $(find <pkg>)/<path> (as a launch file
  // writes it; roslaunch resolves it there, a YAML file leaves it to us).
  static const std::regex package_url(R"(^package://([^/]+)(/.*)?$)");
  static const std::regex find_call(R"(^\$\(find ([^)\s]+)\)(/.*)?$)");
  std::smatch m;
  if (std::regex_match(path, m, package_url) || std::regex_match(path, m, find_call)) {
    const std::string package = m[1].str();
    const std::string folder = package_path(package);
    if (folder.empty()) {
      throw endoddc::io::ConfigError("weights '" + path + "': no ROS package '" + package +
                                     "' on ROS_PACKAGE_PATH (source the workspace that has it)");
    }
    return folder + m[2].str();
  }
  throw endoddc::io::ConfigError(
      "weights '" + path + "' is a relative path: the nodelet runs in its manager's working directory (ROS_HOME "
      "under roslaunch), not yours, so give an absolute path, package://<package>/<path> or "
      "$(find <package>)/<path>");
}

}  // namespace endoddc_ros
