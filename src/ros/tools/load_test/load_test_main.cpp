// endoddc_load_test: overloads a running depth-completion node and reports latency, drops and
// memory (load_test_tool.h; run by scripts/overload_nodelet.sh).
#include <CLI/CLI.hpp>
#include <ros/ros.h>

#include "load_test/load_test_tool.h"

int main(int argc, char** argv) {
  ros::init(argc, argv, "endoddc_load_test", ros::init_options::AnonymousName);
  CLI::App app{"endoddc_load_test: publishes frames at a multiple of the rate the node sustains and reports "
               "latency percentiles, drops and the node's resident memory"};
  endoddc_ros::LoadTestOptions o;
  app.add_option("--rate-factor", o.rate_factor, "publish at this multiple of the sustainable rate");
  app.add_option("--duration", o.duration_s, "seconds of overload");
  app.add_option("--calibration-frames", o.calibration_frames, "frames that measure the sustainable rate");
  app.add_option("--pid", o.pid, "the node's process id (for its resident memory)");
  app.add_option("--height", o.height, "frame height");
  app.add_option("--width", o.width, "frame width");
  app.add_option("--points", o.points, "sparse samples per frame");
  app.add_option("--stats-topic", o.stats_topic, "the node's ~stats");
  app.add_option("--out", o.out_file, "JSON report");
  CLI11_PARSE(app, argc, argv);
  return endoddc_ros::run_load_test(o);
}
