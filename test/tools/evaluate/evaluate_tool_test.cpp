// endoddc_evaluate end to end on tiny synthetic folders written by the project's own writer: the
// command line, the printed summary and summary.json, the sweep, and the one-line errors with a
// non-zero exit status.
#include "evaluate/evaluate_tool.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "data/temp_dir.h"
#include "endoddc/data/image_folder_dataset.h"
#include "endoddc/synthetic/synthetic_writer.h"
#include "endoddc/io/config_error.h"

namespace endoddc::tools {
namespace {

namespace fs = std::filesystem;
using Json = nlohmann::json;

constexpr int64_t kHeight = 64;
constexpr int64_t kWidth = 80;

struct ToolRun {
  int code = 0;
  std::string out, err;
};

ToolRun run_tool_with(std::vector<std::string> args) {
  args.insert(args.begin(), "endoddc_evaluate");
  std::vector<const char*> argv;
  for (const auto& a : args) argv.push_back(a.c_str());
  std::ostringstream out, err;
  ToolRun r;
  r.code = evaluate_main(static_cast<int>(argv.size()), argv.data(), out, err);
  r.out = out.str();
  r.err = err.str();
  return r;
}

// The lines of `err` that report an error (warnings and progress aside).
std::vector<std::string> error_lines(const std::string& err) {
  std::vector<std::string> lines;
  std::stringstream s(err);
  for (std::string line; std::getline(s, line);) {
    if (line.find("error") != std::string::npos) lines.push_back(line);
  }
  return lines;
}

Json read_json(const std::string& path) {
  std::ifstream in(path);
  return Json::parse(in);
}

// A synthetic dataset with a 3-frame test split.
std::string write_dataset(const test::TempDir& dir, synthetic::SynthFormat format) {
  synthetic::SynthWriterOptions w;
  w.out_dir = dir.file(format == synthetic::SynthFormat::kC3vd ? "c3vd" : "h5");
  w.format = format;
  w.frames = 10;
  w.height = kHeight;
  w.width = kWidth;
  w.frames_per_sequence = 5;
  w.split_fractions = {0.5, 0.2, 0.3};
  synthetic::write_synthetic(w);
  return w.out_dir;
}

// The flags every run shares: the tiny model at the frame size, one thread, no progress.
std::vector<std::string> tiny_args(const std::string& data, const std::string& format, const std::string& out) {
  return {"--data", data, "--format", format, "--out", out, "--model", "tiny", "--network-height",
          std::to_string(kHeight), "--network-width", std::to_string(kWidth), "--threads", "1", "--quiet"};
}

TEST(EvaluateTool, ParsesEveryFlag) {
  std::vector<std::string> args{"endoddc_evaluate", "--data", "/d", "--format", "h5", "--out", "/o",
                                "--weights", "w.safetensors", "--points", "50", "--sweep", "50,500,5000,50000",
                                "--frames", "7", "--device", "cpu", "--threads", "3", "--seed", "9",
                                "--panels", "2", "--baselines", "nearest", "--network-height", "128",
                                "--network-width", "160", "--precision", "bf16", "--pattern", "spots",
                                "--spot-radius", "1.5", "--spot-fov", "0.9", "--noise-sigma", "0.2",
                                "--outliers", "0.01", "--no-sample-correction", "--correction-spacing", "2.5",
                                "--self-check", "--fallback", "nearest", "--sampling-steps", "4"};
  std::vector<const char*> argv;
  for (const auto& a : args) argv.push_back(a.c_str());
  std::ostringstream out, err;
  int code = -1;
  const auto config = parse_evaluate_args(static_cast<int>(argv.size()), argv.data(), out, err, code);
  ASSERT_TRUE(config.has_value()) << err.str();
  EXPECT_EQ(config->data_dir, "/d");
  EXPECT_EQ(config->format, "h5");
  EXPECT_EQ(config->out_dir, "/o");
  EXPECT_EQ(config->sweep, (std::vector<int64_t>{50, 500, 5000, 50000}));
  EXPECT_EQ(config->points, 50);
  EXPECT_EQ(config->frames, 7);
  EXPECT_EQ(config->seed, 9u);
  EXPECT_EQ(config->baselines, (std::vector<std::string>{"nearest"}));
  const auto& p = config->pipeline;
  EXPECT_EQ(p.weights, "w.safetensors");
  EXPECT_EQ(p.device, "cpu");
  EXPECT_EQ(p.threads, 3);
  EXPECT_EQ(p.network_height, 128);
  EXPECT_EQ(p.network_width, 160);
  EXPECT_EQ(p.precision, "bf16");
  EXPECT_FALSE(p.sample_correction.enabled);
  EXPECT_DOUBLE_EQ(p.sample_correction.spacing_factor, 2.5);
  EXPECT_TRUE(p.self_check.enabled);
  EXPECT_EQ(p.self_check.fallback, pipeline::Fallback::kNearest);
  EXPECT_EQ(p.sampling.steps, 4);
  const auto e = to_evaluator_options(*config);
  EXPECT_EQ(e.sensor.pattern, data::SparsePattern::kSpots);
  EXPECT_DOUBLE_EQ(e.sensor.spots.radius_px, 1.5);
  EXPECT_DOUBLE_EQ(e.sensor.spots.fov_radius_fraction, 0.9);
  ASSERT_TRUE(e.sensor.noise.has_value());
  EXPECT_DOUBLE_EQ(e.sensor.noise->sigma_mm, 0.2);
  EXPECT_DOUBLE_EQ(e.sensor.noise->relative, 0.0);
  EXPECT_DOUBLE_EQ(e.sensor.noise->outlier_fraction, 0.01);
  // The defaults: PipelineOptions' own but two threads.
  auto expected = pipeline::PipelineOptions{};
  expected.threads = 2;
  EXPECT_EQ(pipeline::pipeline_options_to_json(EvaluateConfig{}.pipeline), pipeline::pipeline_options_to_json(expected));
  EXPECT_FALSE(to_evaluator_options(EvaluateConfig{}).sensor.noise.has_value());
  EXPECT_EQ(e.points, 50);
  EXPECT_EQ(e.seed, 9u);
  EXPECT_EQ(e.panel_frames, 2);
  EXPECT_EQ(e.out_dir, "/o");
  EXPECT_TRUE(e.write_csv);
}

TEST(EvaluateTool, ValidatesFlagCombinations) {
  EvaluateConfig c;
  c.data_dir = "/d";
  c.format = "c3vd";
  c.out_dir = "/o";
  EXPECT_NO_THROW(validate(c));
  auto bad = c;
  bad.pipeline.network_height = 64;  // without a width
  EXPECT_THROW(validate(bad), io::ConfigError);
  bad = c;
  bad.sweep = {50, 0};
  EXPECT_THROW(validate(bad), io::ConfigError);
  bad = c;
  bad.sweep = {50, 50};
  EXPECT_THROW(validate(bad), io::ConfigError);
  bad = c;
  bad.points = -1;
  EXPECT_THROW(validate(bad), io::ConfigError);
  bad = c;
  bad.baselines = {"bilinear"};
  EXPECT_THROW(validate(bad), io::ConfigError);
  bad = c;
  bad.pattern = "grid";
  bad.points = 0;  // a pattern needs a count; 0 means the source's own samples
  EXPECT_THROW(validate(bad), io::ConfigError);
  bad = c;
  bad.pattern = "grid";
  bad.sensor.grid.fov_fraction = 1.5;
  EXPECT_THROW(validate(bad), io::ConfigError);
  bad = c;
  bad.outlier_fraction = 2.0;
  EXPECT_THROW(validate(bad), io::ConfigError);
  bad = c;
  bad.pipeline.self_check.fallback = pipeline::Fallback::kNearest;  // without --self-check
  try {
    validate(bad);
    ADD_FAILURE() << "--fallback without --self-check was accepted";
  } catch (const io::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("--fallback needs --self-check"), std::string::npos) << e.what();
  }
}

TEST(EvaluateTool, HelpAndBadCommandLines) {
  const auto help = run_tool_with({"--help"});
  EXPECT_EQ(help.code, 0);
  EXPECT_NE(help.out.find("--sweep"), std::string::npos);
  const auto missing = run_tool_with({"--format", "c3vd", "--out", "/tmp/x"});
  EXPECT_NE(missing.code, 0);
  EXPECT_NE(missing.err.find("--data"), std::string::npos) << missing.err;
  EXPECT_EQ(error_lines(missing.err).size(), 1u) << missing.err;
  const auto both = run_tool_with({"--data", "/d", "--format", "c3vd", "--out", "/o", "--weights", "w", "--model", "tiny"});
  EXPECT_NE(both.code, 0);
  EXPECT_EQ(error_lines(both.err).size(), 1u) << both.err;
  const auto precision = run_tool_with({"--data", "/d", "--format", "c3vd", "--out", "/o", "--precision", "fp64"});
  EXPECT_NE(precision.code, 0);
  EXPECT_NE(precision.err.find("--precision"), std::string::npos) << precision.err;
  EXPECT_EQ(error_lines(precision.err).size(), 1u) << precision.err;
}

TEST(EvaluateTool, EvaluatesAC3vdFolderAndPrintsTheSummary) {
  test::TempDir dir("evaluate_tool_c3vd");
  const auto data = write_dataset(dir, synthetic::SynthFormat::kC3vd);
  auto args = tiny_args(data, "c3vd", dir.file("out"));
  args.insert(args.end(), {"--frames", "2", "--points", "300", "--panels", "1"});
  const auto r = run_tool_with(args);
  ASSERT_EQ(r.code, 0) << r.err;
  const auto summary_path = dir.file("out/summary.json");
  EXPECT_NE(r.out.find("summary: " + summary_path), std::string::npos) << r.out;
  for (const char* text : {"RMSE", "MAE", "REL", "d1", "latency", "nearest", "ip_basic", "2 frames evaluated"}) {
    EXPECT_NE(r.out.find(text), std::string::npos) << text << " missing in\n" << r.out;
  }
  EXPECT_NE(r.err.find("randomly initialised"), std::string::npos) << r.err;  // random weights are flagged
  const auto j = read_json(summary_path);
  EXPECT_EQ(j.at("frames"), 2);
  EXPECT_EQ(j.at("points"), 300);
  EXPECT_TRUE(j.at("baselines").contains("nearest"));
  EXPECT_TRUE(j.at("baselines").contains("ip_basic"));
  EXPECT_TRUE(fs::exists(dir.file("out/frames.csv")));
  EXPECT_EQ(j.at("panels").size(), 1u);
  EXPECT_TRUE(fs::is_directory(dir.file("out/panels")));
}

TEST(EvaluateTool, SweepOnAnH5Split) {
  test::TempDir dir("evaluate_tool_h5");
  const auto data = write_dataset(dir, synthetic::SynthFormat::kH5);
  auto args = tiny_args(data, "h5", dir.file("out"));
  args.insert(args.end(), {"--frames", "2", "--sweep", "50,500,5000", "--baselines", "nearest,linear", "--panels", "0"});
  const auto r = run_tool_with(args);
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = read_json(dir.file("out/summary.json"));
  ASSERT_TRUE(j.contains("sweep"));
  EXPECT_TRUE(j.at("sweep").contains("50"));
  EXPECT_TRUE(j.at("sweep").contains("500"));
  EXPECT_EQ(j.at("points"), 500);  // the default --points is the top level
  // (50 vs 500 are judged on different valid shares of a random network; see evaluator_test.)
  EXPECT_LT(j.at("sweep").at("5000").at("baselines").at("nearest").at("rmse_mm").get<double>(),
            j.at("sweep").at("50").at("baselines").at("nearest").at("rmse_mm").get<double>());
  EXPECT_EQ(j.at("sweep").at("50").at("points"), 50);
  EXPECT_FALSE(j.at("baselines").contains("ip_basic"));
  // Between samples on a tenth of the pixels the linear interpolation is closer than nearest fill.
  EXPECT_LT(j.at("sweep").at("500").at("baselines").at("linear").at("mae_mm").get<double>(),
            j.at("sweep").at("500").at("baselines").at("nearest").at("mae_mm").get<double>());
  EXPECT_NE(r.out.find("sweep"), std::string::npos) << r.out;
}

TEST(EvaluateTool, UnknownFormatIsAOneLineError) {
  test::TempDir dir("evaluate_tool_format");
  const auto r = run_tool_with(tiny_args(dir.path(), "kitti", dir.file("out")));
  EXPECT_NE(r.code, 0);
  const auto errors = error_lines(r.err);
  ASSERT_EQ(errors.size(), 1u) << r.err;
  EXPECT_EQ(errors[0].rfind("endoddc_evaluate: error: ", 0), 0u) << errors[0];
  EXPECT_NE(errors[0].find("unknown data format 'kitti'"), std::string::npos) << errors[0];
}

TEST(EvaluateTool, MissingFolderIsAOneLineError) {
  test::TempDir dir("evaluate_tool_missing");
  const auto missing = dir.file("no_such_folder");
  const auto r = run_tool_with(tiny_args(missing, "c3vd", dir.file("out")));
  EXPECT_NE(r.code, 0);
  const auto errors = error_lines(r.err);
  ASSERT_EQ(errors.size(), 1u) << r.err;
  EXPECT_NE(errors[0].find(missing), std::string::npos) << errors[0];
  EXPECT_FALSE(fs::exists(dir.file("out/summary.json")));
}

TEST(EvaluateTool, NoFrameEvaluatedExitsNonZero) {
  // One frame whose ground truth is invalid everywhere.
  test::TempDir dir("evaluate_tool_empty");
  data::DepthSample sample;
  sample.rgb = torch::full({3, kHeight, kWidth}, 0.5f);
  sample.sparse_depth_mm = torch::zeros({1, kHeight, kWidth});
  sample.gt_depth_mm = torch::zeros({1, kHeight, kWidth});
  sample.K = data::c3vd_camera().at_size(kWidth, kHeight);
  data::write_folder_frame(dir.file("data/seq/0000"), sample, data::FolderFormat::c3vd());
  const auto r = run_tool_with(tiny_args(dir.file("data"), "c3vd", dir.file("out")));
  EXPECT_NE(r.code, 0);
  const auto errors = error_lines(r.err);
  ASSERT_EQ(errors.size(), 1u) << r.err;
  EXPECT_NE(errors[0].find("no frame evaluated"), std::string::npos) << errors[0];
  EXPECT_FALSE(fs::exists(dir.file("out/summary.json")));
}

}  // namespace
}  // namespace endoddc::tools
