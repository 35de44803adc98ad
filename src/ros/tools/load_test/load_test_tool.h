// endoddc_load_test: drives a running depth-completion node and measures it (the overload check of
// scripts/overload_nodelet.sh).
//
// It publishes synthetic frames (synthetic_bag.h's messages, fresh stamps) on the node's default
// input topics and subscribes to its depth output. First it measures the rate the node sustains
// (one frame at a time, the median round trip); then it publishes at `rate_factor` times that for
// `duration_s` and records, per output, the end-to-end latency (publish to receipt), the node's
// own ~stats (drops, rejections), and the node's resident memory (/proc/<pid>/status) every few
// seconds. With latest-wins threading the latency must stay bounded and memory flat however many
// frames arrive.
#pragma once

#include <cstdint>
#include <string>

namespace endoddc_ros {

struct LoadTestOptions {
  double rate_factor = 2.0;      ///< publish at this multiple of the sustainable rate
  double duration_s = 300.0;     ///< of the overload phase
  int64_t calibration_frames = 10;
  int64_t pid = 0;               ///< the node's process (0 = no memory figures)
  int64_t height = 256, width = 320, points = 500;
  std::string stats_topic = "/endoddc/stats";
  std::string out_file;          ///< JSON report ("" = none)
};

/// Runs the test (ros::init done by the caller) and prints the report. Returns 0, or 1 when the
/// node produced no output.
int run_load_test(const LoadTestOptions& options);

}  // namespace endoddc_ros
