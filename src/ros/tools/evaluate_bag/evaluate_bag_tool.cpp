#include "evaluate_bag/evaluate_bag_tool.h"

#include <memory>

#include "common/tool_main.h"

namespace endoddc_ros {
namespace {

constexpr const char* kProgram = "endoddc_evaluate_bag";

}  // namespace

std::optional<EvaluateBagConfig> parse_evaluate_bag_args(int argc, const char* const* argv, std::ostream& out,
                                                         std::ostream& err, int& exit_code) {
  EvaluateBagConfig c;
  c.evaluation.points = 0;
  auto& s = c.source;
  CLI::App app{"endoddc_evaluate_bag: depth-completion metrics, latency and memory of the pipeline on rosbags with "
               "ground truth, beside the nearest and IP-Basic baselines (as endoddc_evaluate)"};
  app.add_option("--bag", s.bags, "a bag to evaluate (repeat for several; read one after another)")->required();
  app.add_option("--colour-topic", s.topics.colour, "colour images (rgb8, bgr8, mono8)");
  app.add_option("--info-topic", s.topics.camera_info, "their CameraInfo");
  app.add_option("--sparse-topic", s.topics.sparse_image,
                 "sparse depth: a registered depth image (16UC1 mm, 32FC1 m) or a PointCloud2 (moved with the bag's TF)");
  app.add_option("--gt-topic", s.topics.ground_truth, "ground-truth depth (16UC1 mm or 32FC1 m)");
  app.add_option("--gt-scale", s.gt_scale, "multiplies the ground truth after its encoding's units (e.g. 0.1 for "
                                           "16UC1 in 0.1 mm)");
  app.add_option("--recorded", s.recorded_bags,
                 "judge the depth recorded in this bag (e.g. during a replay through the nodelet) instead of running "
                 "the pipeline; repeatable");
  app.add_option("--recorded-topic", s.recorded_topic, "the recorded depth's topic (32FC1 m or 16UC1 mm)");
  bool recorded_self_check = true;
  app.add_option("--recorded-self-check", recorded_self_check,
                 "true: the recording's node held out its self-check samples (the nodelet's default, "
                 "config/endoddc.yaml), so the baselines get the samples it kept (the split is a function of the "
                 "frame, reproduced here); false: it completed from every sample")
      ->default_val(true);
  app.add_option("--time-tolerance", s.time_tolerance_s, "header stamps within this many seconds belong to one frame");
  endoddc::tools::add_evaluation_flags(app, c.evaluation);
  if (!endoddc::tools::parse_command_line(app, kProgram, argc, argv, out, err, exit_code)) return std::nullopt;
  if (!s.recorded_bags.empty()) c.evaluation.pipeline.self_check.enabled = recorded_self_check;
  auto& baselines = c.evaluation.baselines;
  if (baselines.size() == 1 && baselines.front() == "none") baselines.clear();
  return c;
}

endoddc::eval::SweepResult run_evaluate_bag(const EvaluateBagConfig& config, std::ostream& out, std::ostream& err) {
  auto source_options = config.source;
  source_options.max_frames = config.evaluation.frames;
  source_options.warn = [&err](const std::string& m) { err << kProgram << ": warning: " << m << "\n"; };
  const endoddc::eval::FrameSourceFactory factory = [&]() -> std::unique_ptr<endoddc::eval::FrameSource> {
    auto source = std::make_unique<BagFrameSource>(source_options);
    source_options.warn = [](const std::string&) {};  // the first source has said it
    return source;
  };
  auto result = endoddc::tools::run_evaluation(config.evaluation, factory, kProgram, out, err);
  int64_t missing = 0;
  for (const auto& k : result.main.skipped) missing += k.index < 0 ? 1 : 0;
  if (missing > 0) {
    err << kProgram << ": warning: " << missing << " colour frames had no ground truth, sparse depth"
        << (config.source.recorded_bags.empty() ? "" : ", recorded completion")
        << " or CameraInfo within the time tolerance (see summary.json)\n";
  }
  return result;
}

int evaluate_bag_main(int argc, const char* const* argv, std::ostream& out, std::ostream& err) {
  int exit_code = 0;
  const auto config = parse_evaluate_bag_args(argc, argv, out, err, exit_code);
  if (!config) return exit_code;
  return endoddc::tools::run_tool(
      kProgram,
      [&] {
        run_evaluate_bag(*config, out, err);
        return 0;
      },
      err);
}

}  // namespace endoddc_ros
