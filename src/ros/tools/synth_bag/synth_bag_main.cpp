// endoddc_synth_bag: a rosbag of one synthetic endoscope sequence (synthetic_bag.h), on the topics
// the launch files and endoddc_evaluate_bag use by default.
#include <cstdio>
#include <string>

#include <CLI/CLI.hpp>

#include "common/tool_main.h"
#include "endoddc/synthetic/synthetic_writer.h"
#include "endoddc_ros/synthetic_bag.h"

int main(int argc, char** argv) {
  using endoddc_ros::DepthEncoding;
  CLI::App app{"endoddc_synth_bag: writes a bag of a synthetic colon sequence: RGB + CameraInfo, sparse depth as a "
               "registered image and as a ToF-like PointCloud2 (with /tf_static), and ground-truth depth"};
  endoddc_ros::SyntheticBagOptions o;
  o.sequence.frames = 60;
  o.sequence.seed = 1000;  // scenes the shipped model never saw
  o.sequence.frame_rate_hz = 10.0;
  std::string settings = "default", sparse_encoding = "32FC1", gt_encoding = "32FC1";
  bool quiet = false;
  app.add_option("--out", o.out_file, "the bag to write")->required();
  app.add_option("--frames", o.sequence.frames, "frames of the sequence")->check(CLI::PositiveNumber);
  app.add_option("--seed", o.sequence.seed, "seed of the scene and its camera path");
  app.add_option("--height", o.sequence.height, "image height")->check(CLI::PositiveNumber);
  app.add_option("--width", o.sequence.width, "image width")->check(CLI::PositiveNumber);
  app.add_option("--rate", o.sequence.frame_rate_hz, "frame rate of the stamps (Hz)");
  app.add_option("--step-mm", o.sequence.sequence_step_mm, "camera advance between frames (mm)");
  app.add_option("--points", o.points, "sparse samples per frame, uniform over the valid ground truth");
  app.add_option("--sparse-seed", o.sparse_seed, "seed of the sparse sampling (as endoddc_evaluate --seed)");
  app.add_option("--settings", settings, "renderer settings, as endoddc_synth --settings")
      ->check(CLI::IsMember(endoddc::synthetic::synth_settings_names()));
  app.add_option("--sparse-encoding", sparse_encoding, "32FC1 (metres, NaN = none) or 16UC1 (mm, 0 = none)")
      ->check(CLI::IsMember({"32FC1", "16UC1"}));
  app.add_option("--gt-encoding", gt_encoding, "32FC1 (metres) or 16UC1 (mm)")->check(CLI::IsMember({"32FC1", "16UC1"}));
  app.add_flag("--quiet", quiet, "no progress output");
  CLI11_PARSE(app, argc, argv);

  return endoddc::tools::run_tool("endoddc_synth_bag", [&] {
    o.sequence.settings = endoddc::synthetic::parse_synth_settings(settings);
    o.sparse_encoding = sparse_encoding == "16UC1" ? DepthEncoding::kMillimetres16 : DepthEncoding::kMetres32;
    o.gt_encoding = gt_encoding == "16UC1" ? DepthEncoding::kMillimetres16 : DepthEncoding::kMetres32;
    const auto report = endoddc_ros::write_synthetic_bag(o, [&](int64_t done, int64_t total) {
      if (!quiet && (done == total || done % 20 == 0)) {
        std::fprintf(stderr, "\r%lld / %lld frames", static_cast<long long>(done), static_cast<long long>(total));
        if (done == total) std::fprintf(stderr, "\n");
      }
    });
    std::printf("wrote %s: %lld frames over %.2f s at %.1f Hz, %.1f MB\n", o.out_file.c_str(),
                static_cast<long long>(report.frames), report.duration_s, o.sequence.frame_rate_hz,
                static_cast<double>(report.bytes) / 1e6);
    return 0;
  });
}
