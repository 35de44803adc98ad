// The evaluator over synthetic colon frames with the tiny model (random weights): its baseline
// metrics equal a direct computation, runs are reproducible, reports (CSV, JSON, panels) hold what
// they promise, frames that cannot be used are skipped, the sweep improves with more points, and
// the error paths name the problem.
#include "endoddc/eval/evaluator.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include <algorithm>
#include <deque>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "data/temp_dir.h"
#include "endoddc/common/depth_constants.h"
#include "endoddc/data/baselines.h"
#include "endoddc/data/data_error.h"
#include "endoddc/data/random.h"
#include "endoddc/data/sensor_range.h"
#include "endoddc/data/sparse_sampling.h"
#include "endoddc/synthetic/synthetic_colon_dataset.h"
#include "endoddc/synthetic/synthetic_writer.h"
#include "endoddc/eval/depth_panel.h"
#include "endoddc/io/config_error.h"
#include "endoddc/io/options_document.h"
#include "eval/png_size.h"

namespace endoddc::eval {
namespace {

namespace fs = std::filesystem;
using Json = nlohmann::json;

constexpr int64_t kHeight = 64;
constexpr int64_t kWidth = 80;
constexpr int64_t kFrames = 3;

synthetic::SyntheticColonDatasetOptions synthetic_options(int64_t frames = kFrames) {
  synthetic::SyntheticColonDatasetOptions o;
  o.render.height = kHeight;
  o.render.width = kWidth;
  o.frames = frames;
  o.frames_per_sequence = frames;
  o.seed = 7;
  return o;
}

std::unique_ptr<FrameSource> synthetic_source(int64_t max_frames = 0) {
  return std::make_unique<DatasetFrameSource>(synthetic::SyntheticColonDataset(synthetic_options()), "synthetic", max_frames);
}

// One pipeline for all tests (building it is the slow part); random weights from a fixed seed.
pipeline::CompletionPipeline& tiny_pipeline() {
  static auto* pipeline = [] {
    torch::manual_seed(0);
    pipeline::PipelineOptions o;
    o.model = "tiny";
    o.network_height = kHeight;
    o.network_width = kWidth;
    o.threads = 1;
    return new pipeline::CompletionPipeline(o);
  }();
  return *pipeline;
}

EvaluatorOptions options_with(std::vector<std::string> baselines, int64_t points = 200) {
  EvaluatorOptions o;
  o.points = points;
  o.baselines = std::move(baselines);
  return o;
}

std::string read_text(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> lines;
  std::stringstream s(text);
  for (std::string line; std::getline(s, line);) lines.push_back(line);
  return lines;
}

// A source of prepared frames.
class ListSource : public FrameSource {
 public:
  explicit ListSource(std::vector<EvalFrame> frames) : frames_(frames.begin(), frames.end()) {}
  std::optional<EvalFrame> next() override {
    if (frames_.empty()) return std::nullopt;
    auto f = std::move(frames_.front());
    frames_.pop_front();
    return f;
  }
  std::string describe() const override { return "list"; }

 private:
  std::deque<EvalFrame> frames_;
};

EvalFrame synthetic_frame(size_t index) {
  synthetic::SyntheticColonDataset dataset(synthetic_options());
  return DatasetFrameSource::to_eval_frame(dataset.get(index));
}

void expect_metrics_eq(const DepthMetrics& a, const DepthMetrics& b, const std::string& what) {
  EXPECT_EQ(a.as_array(), b.as_array()) << what;
}

TEST(DatasetFrameSource, ConvertsSamplesAndStopsAtMaxFrames) {
  synthetic::SyntheticColonDataset dataset(synthetic_options());
  const auto sample = dataset.get(0);
  DatasetFrameSource source(dataset, "synthetic", 2);
  EXPECT_EQ(source.size(), 2u);
  EXPECT_NE(source.describe().find("synthetic"), std::string::npos);
  auto frame = source.next();
  ASSERT_TRUE(frame.has_value());
  ASSERT_EQ(frame->input.image.sizes(), (std::vector<int64_t>{kHeight, kWidth, 3}));
  EXPECT_EQ(frame->input.image.scalar_type(), torch::kUInt8);
  EXPECT_TRUE(torch::equal(frame->input.image,
                           (sample.rgb * 255.0).round().clamp(0, 255).to(torch::kUInt8).permute({1, 2, 0})));
  EXPECT_EQ(frame->input.channel_order, pipeline::ChannelOrder::kRgb);
  EXPECT_TRUE(frame->input.K == sample.K);
  EXPECT_TRUE(torch::equal(frame->gt_depth_mm, sample.gt_depth_mm[0]));
  EXPECT_TRUE(torch::equal(frame->input.sparse_depth_mm, sample.sparse_depth_mm[0]));
  EXPECT_FALSE(frame->input.sparse_points_mm.defined());
  EXPECT_EQ(frame->id, sample.id);
  EXPECT_TRUE(source.next().has_value());
  EXPECT_FALSE(source.next().has_value());
}

TEST(Evaluator, BaselineAndModelMetricsEqualADirectComputation) {
  auto& pipeline = tiny_pipeline();
  Evaluator evaluator(pipeline, options_with({"nearest"}));
  auto source = synthetic_source();
  const auto summary = evaluator.run(*source);
  ASSERT_EQ(summary.frames, kFrames);
  ASSERT_EQ(summary.records.size(), static_cast<size_t>(2 * kFrames));

  MetricsAccumulator nearest_mean;
  for (int64_t i = 0; i < kFrames; ++i) {
    auto frame = synthetic_frame(static_cast<size_t>(i));
    // The evaluator's protocol, spelled out: 200 GT samples seeded by (seed, index).
    data::Rng rng(data::mix_seed(43, static_cast<uint64_t>(i)));
    const auto sparse = data::sample_uniform(frame.gt_depth_mm.unsqueeze(0), 200, rng);  // [1,H,W]
    frame.input.sparse_depth_mm = sparse[0];
    const auto completion = pipeline.complete(frame.input);
    // Judged where the GT is valid and the network sees the frame; invalid output counts as 0 mm.
    const auto mask = (frame.gt_depth_mm > kValidDepthThresholdMm) & completion.supported;
    const auto gt_eval = torch::where(mask, frame.gt_depth_mm, torch::zeros_like(frame.gt_depth_mm));
    const auto nearest = compute_depth_metrics(data::nearest_fill(sparse)[0], gt_eval);
    const auto model = compute_depth_metrics(completion.depth_mm, gt_eval);

    const auto& model_record = summary.records[static_cast<size_t>(2 * i)];
    const auto& nearest_record = summary.records[static_cast<size_t>(2 * i + 1)];
    EXPECT_EQ(model_record.method, "model");
    EXPECT_EQ(nearest_record.method, "nearest");
    EXPECT_EQ(nearest_record.index, i);
    EXPECT_EQ(nearest_record.id, frame.id);
    expect_metrics_eq(nearest_record.metrics, nearest, "nearest, frame " + std::to_string(i));
    expect_metrics_eq(model_record.metrics, model, "model, frame " + std::to_string(i));
    EXPECT_EQ(model_record.sparse_count, 200);
    EXPECT_DOUBLE_EQ(model_record.coverage,
                     (mask & completion.valid).sum().item<double>() / mask.sum().item<double>());
    EXPECT_EQ(nearest_record.coverage, model_record.coverage);  // judged on the same pixels
    nearest_mean.add(nearest);
  }
  ASSERT_EQ(summary.baselines.size(), 1u);
  EXPECT_EQ(summary.baselines[0].name, "nearest");
  expect_metrics_eq(summary.baselines[0].metrics, nearest_mean.mean(), "nearest mean");
  EXPECT_GT(summary.model_summary.latency.median_ms, 0.0);
  EXPECT_EQ(summary.model_summary.latency.count, kFrames);
  EXPECT_EQ(summary.baselines[0].latency.count, kFrames);
  EXPECT_GT(summary.peak_host_memory_mb, 0.0);
  EXPECT_DOUBLE_EQ(summary.sparse_count, 200.0);
  EXPECT_GT(summary.coverage, 0.0);
  EXPECT_LE(summary.coverage, 1.0);
  EXPECT_EQ(summary.device, "cpu");
  EXPECT_FALSE(summary.model.empty());
  EXPECT_TRUE(summary.frames_csv.empty());  // no out_dir: no files
  EXPECT_TRUE(summary.summary_json.empty());
}

TEST(Evaluator, RunsAreReproducibleAndFramesIndependentOfEachOther) {
  auto& pipeline = tiny_pipeline();
  test::TempDir dir_a("evaluator_repro_a"), dir_b("evaluator_repro_b");
  auto options = options_with({"nearest", "ip_basic"});
  options.out_dir = dir_a.path();
  const auto a = Evaluator(pipeline, options).run(*synthetic_source());
  options.out_dir = dir_b.path();
  const auto b = Evaluator(pipeline, options).run(*synthetic_source());
  ASSERT_EQ(a.records.size(), b.records.size());
  for (size_t i = 0; i < a.records.size(); ++i) {
    expect_metrics_eq(a.records[i].metrics, b.records[i].metrics, "record " + std::to_string(i));
  }
  expect_metrics_eq(a.model_summary.metrics, b.model_summary.metrics, "model");
  const auto ja = Json::parse(read_text(a.summary_json)), jb = Json::parse(read_text(b.summary_json));
  EXPECT_EQ(ja["metrics"], jb["metrics"]);
  EXPECT_EQ(ja["baselines"]["nearest"]["metrics"], jb["baselines"]["nearest"]["metrics"]);
  EXPECT_EQ(ja["baselines"]["ip_basic"]["metrics"], jb["baselines"]["ip_basic"]["metrics"]);

  // Frame 0 alone gets the same samples, hence the same numbers, as within the full run.
  const auto first = Evaluator(pipeline, options_with({"nearest", "ip_basic"})).run(*synthetic_source(1));
  ASSERT_EQ(first.frames, 1);
  for (size_t m = 0; m < 3; ++m) expect_metrics_eq(first.records[m].metrics, a.records[m].metrics, "frame 0");

  // Another seed draws other samples.
  auto reseeded = options_with({"nearest"});
  reseeded.seed = 44;
  const auto c = Evaluator(pipeline, reseeded).run(*synthetic_source(1));
  EXPECT_NE(c.records[1].metrics.rmse, a.records[1].metrics.rmse);
}

TEST(Evaluator, WritesCsvSummaryAndPanels) {
  test::TempDir dir("evaluator_files");
  auto options = options_with({"nearest", "ip_basic"});
  options.out_dir = dir.file("out");
  options.panel_frames = 2;
  const auto summary = Evaluator(tiny_pipeline(), options).run(*synthetic_source());

  // frames.csv: the header and one row per frame and method.
  ASSERT_EQ(summary.frames_csv, dir.file("out/frames.csv"));
  const auto lines = lines_of(read_text(summary.frames_csv));
  std::string header;
  for (const auto& c : frames_csv_columns()) header += (header.empty() ? "" : ",") + c;
  ASSERT_EQ(lines.size(), static_cast<size_t>(1 + 3 * kFrames));
  EXPECT_EQ(lines[0], header);
  EXPECT_EQ(lines[0].substr(0, 40), "index,id,method,rmse_mm,mae_mm,irmse_per");
  const auto columns = frames_csv_columns().size();
  for (size_t i = 1; i < lines.size(); ++i) {
    EXPECT_EQ(static_cast<size_t>(std::count(lines[i].begin(), lines[i].end(), ',')), columns - 1) << lines[i];
    const char* method = (i - 1) % 3 == 0 ? ",model," : (i - 1) % 3 == 1 ? ",nearest," : ",ip_basic,";
    EXPECT_NE(lines[i].find(method), std::string::npos) << lines[i];
    EXPECT_EQ(lines[i].substr(0, 2), std::to_string((i - 1) / 3) + ",");
  }

  // summary.json: the promised keys.
  ASSERT_EQ(summary.summary_json, dir.file("out/summary.json"));
  const auto j = Json::parse(read_text(summary.summary_json));
  EXPECT_EQ(j.at("frames"), kFrames);
  EXPECT_EQ(j.at("skipped"), 0);
  for (const char* key : {"rmse_mm", "mae_mm", "rel", "delta1", "coverage", "peak_host_memory_mb", "sparse_count"}) {
    EXPECT_TRUE(j.at(key).is_number()) << key;
  }
  EXPECT_EQ(j.at("rmse_mm"), j.at("metrics").at("rmse_mm"));
  EXPECT_EQ(j.at("delta1"), j.at("metrics").at("delta1"));
  EXPECT_DOUBLE_EQ(j.at("rmse_mm").get<double>(), summary.model_summary.metrics.rmse);
  EXPECT_EQ(j.at("metrics").size(), 11u);
  for (const char* key : metric_keys()) EXPECT_TRUE(j.at("metrics").contains(key)) << key;
  for (const char* key : {"median", "p90", "p99", "mean"}) EXPECT_TRUE(j.at("latency_ms").at(key).is_number()) << key;
  EXPECT_EQ(j.at("stage_latency_median_ms").size(), pipeline::kPipelineStageCount);
  EXPECT_TRUE(j.at("stage_latency_median_ms").contains("backbone"));
  EXPECT_GT(j.at("peak_host_memory_mb").get<double>(), 0.0);
  EXPECT_EQ(j.at("model"), tiny_pipeline().model_name());
  EXPECT_EQ(j.at("device"), "cpu");
  EXPECT_EQ(j.at("points"), 200);
  for (const char* name : {"nearest", "ip_basic"}) {
    const auto& b = j.at("baselines").at(name);
    for (const char* key : {"rmse_mm", "mae_mm", "rel", "delta1"}) EXPECT_TRUE(b.at(key).is_number()) << name << key;
    EXPECT_EQ(b.at("metrics").size(), 11u);
    EXPECT_EQ(b.at("rmse_mm"), b.at("metrics").at("rmse_mm"));
  }
  EXPECT_EQ(j.at("baselines").at("nearest").at("rmse_mm").get<double>(), summary.baselines[0].metrics.rmse);
  EXPECT_FALSE(j.contains("sweep"));

  // Panels of the first two frames, RGB | sparse | model | GT | error + 2 x (baseline, error).
  ASSERT_EQ(summary.panel_files.size(), 2u);
  synthetic::SyntheticColonDataset dataset(synthetic_options());
  for (size_t i = 0; i < 2; ++i) {
    const auto expected = dir.file("out/panels/" + panel_file_name(static_cast<int64_t>(i), dataset.get(i).id));
    EXPECT_EQ(summary.panel_files[i], expected);
    const auto size = test::png_size(expected);
    ASSERT_TRUE(size.has_value()) << expected;
    EXPECT_EQ(size->first, static_cast<uint32_t>(panel_column_count(2) * kWidth));
    EXPECT_EQ(size->second, static_cast<uint32_t>(kHeight + panel_label_height(kWidth, true)));
  }
  EXPECT_FALSE(fs::exists(dir.file("out/panels/" + panel_file_name(2, dataset.get(2).id))));
}

TEST(Evaluator, SkipsFramesWithoutGroundTruthOrRejectedByThePipeline) {
  std::vector<EvalFrame> frames;
  frames.push_back(synthetic_frame(0));
  frames.push_back(synthetic_frame(1));
  frames.back().gt_depth_mm = torch::zeros_like(frames.back().gt_depth_mm);
  frames.back().id = "no_gt";
  frames.push_back(synthetic_frame(2));
  frames.back().input.sparse_depth_mm = torch::zeros_like(frames.back().gt_depth_mm);  // no sparse point at all
  frames.back().id = "no_sparse";
  frames.push_back(synthetic_frame(2));
  frames.back().gt_depth_mm = torch::zeros({kHeight + 1, kWidth});
  frames.back().id = "wrong_size";
  ListSource source(frames);
  // points = 0: the frames' own sparse input (frame 0 carries the dataset's 500 samples).
  const auto summary = Evaluator(tiny_pipeline(), options_with({"nearest"}, 0)).run(source);
  EXPECT_EQ(summary.frames, 1);
  ASSERT_EQ(summary.skipped.size(), 3u);
  EXPECT_EQ(summary.skipped[0].index, 1);
  EXPECT_EQ(summary.skipped[0].id, "no_gt");
  EXPECT_NE(summary.skipped[0].reason.find("ground-truth"), std::string::npos) << summary.skipped[0].reason;
  EXPECT_EQ(summary.skipped[1].index, 2);
  EXPECT_EQ(summary.skipped[1].id, "no_sparse");
  EXPECT_FALSE(summary.skipped[1].reason.empty());
  EXPECT_EQ(summary.skipped[2].id, "wrong_size");
  EXPECT_NE(summary.skipped[2].reason.find("differs"), std::string::npos) << summary.skipped[2].reason;
  EXPECT_EQ(summary.records.size(), 2u);
  EXPECT_EQ(summary.records[0].sparse_count, 500);
}

TEST(Evaluator, SparsePointsAreProjectedForTheBaselines) {
  // A frame given as points: the baselines see the same samples as the pipeline.
  auto frame = synthetic_frame(0);
  const auto& K = frame.input.K;
  const auto v = torch::arange(kHeight).unsqueeze(1).expand({kHeight, kWidth}).to(torch::kFloat32);
  const auto u = torch::arange(kWidth).unsqueeze(0).expand({kHeight, kWidth}).to(torch::kFloat32);
  const auto z = frame.input.sparse_depth_mm;
  const auto m = z > kValidDepthThresholdMm;
  const auto points = torch::stack({((u - K.cx) * z / K.fx).masked_select(m), ((v - K.cy) * z / K.fy).masked_select(m),
                                    z.masked_select(m)},
                                   1);  // [N,3]
  auto as_points = frame;
  as_points.input.sparse_depth_mm = torch::Tensor();
  as_points.input.sparse_points_mm = points;
  ListSource a({frame}), b({as_points});
  const auto from_image = Evaluator(tiny_pipeline(), options_with({"nearest"}, 0)).run(a);
  const auto from_points = Evaluator(tiny_pipeline(), options_with({"nearest"}, 0)).run(b);
  EXPECT_EQ(from_points.records[1].sparse_count, from_image.records[1].sparse_count);
  EXPECT_NEAR(from_points.records[1].metrics.rmse, from_image.records[1].metrics.rmse,
              1e-3 * from_image.records[1].metrics.rmse + 1e-6);
}

TEST(Evaluator, NothingEvaluatedThrows) {
  auto frame = synthetic_frame(0);
  frame.gt_depth_mm = torch::zeros_like(frame.gt_depth_mm);
  frame.id = "empty_gt";
  ListSource all_invalid({frame});
  try {
    Evaluator(tiny_pipeline(), options_with({"nearest"})).run(all_invalid);
    FAIL() << "no exception";
  } catch (const EvalError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("no frame evaluated"), std::string::npos) << what;
    EXPECT_NE(what.find("empty_gt"), std::string::npos) << what;
  }
  ListSource empty(std::vector<EvalFrame>{});
  try {
    Evaluator(tiny_pipeline(), options_with({"nearest"})).run(empty);
    FAIL() << "no exception";
  } catch (const EvalError& e) {
    EXPECT_NE(std::string(e.what()).find("no frame"), std::string::npos) << e.what();
  }
}

TEST(Evaluator, RejectsInvalidOptions) {
  EXPECT_THROW(Evaluator(tiny_pipeline(), options_with({"bilinear"})), EvalError);
  EXPECT_THROW(Evaluator(tiny_pipeline(), options_with({"nearest", "nearest"})), EvalError);
  EXPECT_THROW(Evaluator(tiny_pipeline(), options_with({}, -1)), EvalError);
  EXPECT_NO_THROW(Evaluator(tiny_pipeline(), options_with({})));
}

TEST(Sweep, WritesOneBlockPerCountAndMorePointsHelpTheNearestBaseline) {
  test::TempDir dir("evaluator_sweep");
  auto options = options_with({"nearest"}, 500);
  options.out_dir = dir.path();
  options.panel_frames = 1;
  const auto result = run_sweep(tiny_pipeline(), options, [] { return synthetic_source(2); }, {50, 500, 5000});
  ASSERT_EQ(result.sweep.size(), 3u);
  EXPECT_EQ(result.sweep[0].points, 50);
  EXPECT_EQ(result.sweep[1].points, 500);
  EXPECT_EQ(result.sweep[2].points, 5000);
  EXPECT_EQ(result.sweep[0].summary.points, 50);
  EXPECT_EQ(result.sweep[0].summary.sparse_count, 50.0);
  const double rmse_50 = result.sweep[0].summary.baselines[0].metrics.rmse;
  // Every count is judged on the same pixels (the valid GT the network sees), so more samples make
  // nearest fill better; with 5000 of the 5120 pixels measured it is nearly exact.
  const double rmse_500 = result.sweep[1].summary.baselines[0].metrics.rmse;
  const double rmse_5000 = result.sweep[2].summary.baselines[0].metrics.rmse;
  EXPECT_LT(rmse_500, rmse_50);
  EXPECT_LT(rmse_5000, 0.5 * rmse_500);

  const auto j = Json::parse(read_text(dir.file("summary.json")));
  ASSERT_TRUE(j.contains("sweep"));
  for (const char* n : {"50", "500"}) {
    const auto& block = j.at("sweep").at(n);
    for (const char* key : {"frames", "rmse_mm", "mae_mm", "rel", "delta1", "metrics", "latency_ms", "baselines"}) {
      EXPECT_TRUE(block.contains(key)) << n << " " << key;
    }
    EXPECT_TRUE(block.at("baselines").at("nearest").contains("rmse_mm")) << n;
  }
  EXPECT_EQ(j.at("sweep").at("50").at("points"), 50);
  EXPECT_DOUBLE_EQ(j.at("sweep").at("50").at("baselines").at("nearest").at("rmse_mm").get<double>(), rmse_50);
  // The top level is the main run (options.points = 500), which the 500 block reuses.
  EXPECT_EQ(j.at("points"), 500);
  EXPECT_EQ(j.at("metrics"), j.at("sweep").at("500").at("metrics"));
  EXPECT_EQ(j.at("frames"), 2);
  // Only the main run writes a CSV and panels.
  EXPECT_EQ(lines_of(read_text(dir.file("frames.csv"))).size(), 1u + 2u * 2u);
  EXPECT_EQ(result.main.panel_files.size(), 1u);
}

// A named sensor pattern gives every method the same samples: the pattern's own pixels (a ToF grid
// here, rows x cols of them), for the main run and for each count of the sweep.
TEST(Sweep, EveryCountOfAPatternIsMeasuredWithThatPattern) {
  auto options = options_with({"nearest"}, 48);
  options.sensor.pattern = data::SparsePattern::kGrid;
  const auto result = run_sweep(tiny_pipeline(), options, [] { return synthetic_source(2); }, {48, 400});
  ASSERT_EQ(result.sweep.size(), 2u);
  EXPECT_EQ(result.main.pattern, "grid");
  for (size_t k = 0; k < result.sweep.size(); ++k) {
    const auto& point = result.sweep[k];
    const auto sensor = data::sensor_for_count(options.sensor, point.points, kHeight, kWidth);
    EXPECT_EQ(point.summary.pattern, "grid");
    for (int64_t i = 0; i < 2; ++i) {
      auto frame = synthetic_frame(static_cast<size_t>(i));
      data::Rng rng(data::mix_seed(43, static_cast<uint64_t>(i)));
      data::DepthSample truth;
      truth.gt_depth_mm = frame.gt_depth_mm.unsqueeze(0);
      const auto sparse = data::simulate_sparse_depth(truth, sensor, rng);  // [1,H,W]
      EXPECT_LE((sparse > 0).sum().item<int64_t>(), sensor.grid.rows * sensor.grid.cols);
      const auto& record = point.summary.records[static_cast<size_t>(2 * i)];
      EXPECT_EQ(record.sparse_count, (sparse > 0).sum().item<int64_t>()) << point.points << " frame " << i;
      const auto mask = (frame.gt_depth_mm > kValidDepthThresholdMm);
      const auto gt_eval = torch::where(mask, frame.gt_depth_mm, torch::zeros_like(frame.gt_depth_mm));
      expect_metrics_eq(point.summary.records[static_cast<size_t>(2 * i + 1)].metrics,
                        compute_depth_metrics(data::nearest_fill(sparse)[0], gt_eval), "nearest on the grid");
    }
  }
  // A grid is not a uniform draw: nearest fill sees other samples and scores otherwise.
  auto uniform = options_with({"nearest"}, 48);
  const auto other = Evaluator(tiny_pipeline(), uniform).run(*synthetic_source(2));
  EXPECT_NE(other.baselines[0].metrics.rmse, result.main.baselines[0].metrics.rmse);
}

TEST(Sweep, RejectsBadCounts) {
  auto factory = [] { return synthetic_source(1); };
  const auto options = options_with({"nearest"});
  EXPECT_THROW(run_sweep(tiny_pipeline(), options, factory, {}), EvalError);
  EXPECT_THROW(run_sweep(tiny_pipeline(), options, factory, {50, 0}), EvalError);
  EXPECT_THROW(run_sweep(tiny_pipeline(), options, factory, {50, 50}), EvalError);
}

TEST(MakeDatasetSource, ReadsTheTestSplitOfSynthFolders) {
  test::TempDir dir("evaluator_sources");
  for (const auto format : {synthetic::SynthFormat::kC3vd, synthetic::SynthFormat::kH5}) {
    synthetic::SynthWriterOptions w;
    w.out_dir = dir.file(format == synthetic::SynthFormat::kC3vd ? "c3vd" : "h5");
    w.format = format;
    w.frames = 10;
    w.height = kHeight;
    w.width = kWidth;
    w.frames_per_sequence = 5;
    w.split_fractions = {0.6, 0.2, 0.2};
    synthetic::write_synthetic(w);
    const std::string name = format == synthetic::SynthFormat::kC3vd ? "c3vd" : "h5";
    auto source = make_dataset_source(w.out_dir, name, 0);
    int64_t count = 0;
    while (auto frame = source->next()) {
      ++count;
      EXPECT_EQ(frame->input.image.sizes(), (std::vector<int64_t>{kHeight, kWidth, 3}));
      EXPECT_NE(frame->id.find("test"), std::string::npos) << frame->id;
      EXPECT_GT((frame->gt_depth_mm > 0).sum().item<int64_t>(), 0);
    }
    EXPECT_EQ(count, 2) << name;  // the test split only
    EXPECT_NE(source->describe().find("test"), std::string::npos) << source->describe();
    auto limited = make_dataset_source(w.out_dir, name, 1);
    EXPECT_TRUE(limited->next().has_value());
    EXPECT_FALSE(limited->next().has_value());
  }
  // A folder without a test/ subfolder is read whole (here: the train split's folder).
  auto train = make_dataset_source(dir.file("c3vd/train"), "c3vd", 0);
  int64_t count = 0;
  while (train->next()) ++count;
  EXPECT_EQ(count, 6);
  // The h5 split file itself.
  EXPECT_NO_THROW(make_dataset_source(dir.file("h5/split.json"), "h5", 0));
}

TEST(MakeDatasetSource, ErrorsNameTheProblem) {
  test::TempDir dir("evaluator_source_errors");
  try {
    make_dataset_source(dir.path(), "kitti", 0);
    FAIL() << "no exception";
  } catch (const io::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("unknown data format 'kitti'"), std::string::npos) << e.what();
  }
  const auto missing = dir.file("missing");
  for (const char* format : {"c3vd", "h5", "stereomis"}) {
    try {
      make_dataset_source(missing, format, 0);
      FAIL() << "no exception for " << format;
    } catch (const data::DataError& e) {
      EXPECT_EQ(e.path(), missing) << e.what();
    }
  }
  EXPECT_THROW(make_dataset_source(dir.path(), "c3vd", 0), data::DataError);  // no frames
  try {
    make_dataset_source(dir.path(), "h5", 0);  // no split.json
    FAIL() << "no exception";
  } catch (const data::DataError& e) {
    EXPECT_NE(std::string(e.what()).find("split.json"), std::string::npos) << e.what();
  }
}

TEST(SanitizeId, KeepsSafeCharactersAndTheTail) {
  EXPECT_EQ(sanitize_id("test/seq_000/0001_color.png"), "test_seq_000_0001_color.png");
  EXPECT_EQ(sanitize_id("a b:c"), "a_b_c");
  EXPECT_EQ(sanitize_id(""), "frame");
  const std::string long_id(100, 'x');
  EXPECT_EQ(sanitize_id(long_id + "_end").size(), 80u);
  EXPECT_EQ(sanitize_id(long_id + "_end").substr(76), "_end");
  EXPECT_EQ(panel_file_name(3, "/data/test/seq_000/0003_color.png"), "0003__data_test_seq_000_0003_color.png");
  EXPECT_EQ(panel_file_name(12, "test/seq_001/0002.h5"), "0012_test_seq_001_0002.png");
  EXPECT_EQ(panel_file_name(12345, "bag@1.25"), "12345_bag_1.25.png");
}

TEST(EvaluatorOptions, ReadAndWriteThroughTheOneSchema) {
  EvaluatorOptions options;
  io::read_options(io::parse_options_document("points: 50\nbaselines: [nearest]\npanel_frames: 0\n", "e.yaml"),
                   "e.yaml", "evaluator option", options);
  EXPECT_EQ(options.points, 50);
  EXPECT_EQ(options.baselines, (std::vector<std::string>{"nearest"}));
  EXPECT_EQ(options.panel_frames, 0);
  EXPECT_EQ(io::write_options(options).at("points"), 50);
  io::read_options(io::parse_options_document("sensor: {pattern: spots, spot_radius_px: 1.5}\n", "e.yaml"), "e.yaml",
                   "evaluator option", options);
  EXPECT_EQ(options.sensor.pattern, data::SparsePattern::kSpots);
  EXPECT_DOUBLE_EQ(options.sensor.spots.radius_px, 1.5);
  EXPECT_EQ(io::write_options(options).at("sensor").at("pattern"), "spots");
  EvaluatorOptions untouched;
  EXPECT_THROW(io::read_options(io::parse_options_document("pionts: 50\n", "e.yaml"), "e.yaml", "evaluator option",
                                untouched),
               io::ConfigError);
}

// The tiny model with the self-check on (random weights from seed 0) and the network's depth as it
// comes (no fine detail, no sample correction, which would pull it to the samples): a network
// worse than nearest fill on every frame.
pipeline::PipelineOptions self_checked_options(pipeline::Fallback fallback = pipeline::Fallback::kNone) {
  torch::manual_seed(0);
  pipeline::PipelineOptions p;
  p.model = "tiny";
  p.network_height = kHeight;
  p.network_width = kWidth;
  p.threads = 1;
  p.fine_detail.enabled = false;
  p.sample_correction.enabled = false;
  p.self_check.enabled = true;
  p.self_check.fallback = fallback;
  return p;
}

// The self-check's report: a random network is worse than nearest fill on every frame, the
// self-check says so, and the truth (GT) agrees; frames.csv carries the per-frame estimates.
TEST(Evaluator, ReportsHowTheSelfCheckTracksTheTruth) {
  test::TempDir dir("eval_self_check");
  pipeline::CompletionPipeline checked(self_checked_options());
  auto o = options_with({"nearest"});
  o.out_dir = dir.path();
  auto source = synthetic_source();
  const auto s = Evaluator(checked, o).run(*source);
  ASSERT_TRUE(s.self_check.has_value());
  EXPECT_EQ(s.self_check->checked_frames, kFrames);
  EXPECT_EQ(s.self_check->model_worse_frames, kFrames);
  EXPECT_EQ(s.self_check->truly_worse_frames, kFrames);
  EXPECT_DOUBLE_EQ(s.self_check->verdict_agreement, 1.0);
  // The reported correlation orders the frames by the self-check's MAE estimate and by the true
  // MAE of the same frames, Spearman's way (distinct values here, so plain ranks).
  std::vector<double> estimated, truth;
  for (const auto& r : s.records) {
    if (r.method != "model") continue;
    estimated.push_back(r.self_check.model_mae_mm);
    truth.push_back(r.network_metrics.mae);
    EXPECT_DOUBLE_EQ(r.network_metrics.mae, r.metrics.mae);  // no fallback: the network's depth is published
  }
  auto ranks = [](const std::vector<double>& v) {
    std::vector<double> rank(v.size());
    for (size_t i = 0; i < v.size(); ++i) {
      for (size_t j = 0; j < v.size(); ++j) rank[i] += v[j] < v[i] ? 1.0 : 0.0;
    }
    return rank;
  };
  const auto ra = ranks(estimated), rb = ranks(truth);
  const double n = static_cast<double>(ra.size());
  double d2 = 0.0;
  for (size_t i = 0; i < ra.size(); ++i) d2 += (ra[i] - rb[i]) * (ra[i] - rb[i]);
  ASSERT_EQ(ra.size(), static_cast<size_t>(kFrames));
  EXPECT_NEAR(s.self_check->mae_rank_correlation, 1.0 - 6.0 * d2 / (n * (n * n - 1.0)), 1e-12);
  const auto summary = Json::parse(read_text(s.summary_json));
  EXPECT_EQ(summary.at("self_check").at("checked_frames"), kFrames);
  const auto rows = lines_of(read_text(s.frames_csv));
  ASSERT_EQ(rows.size(), 1 + 2 * kFrames);
  EXPECT_NE(rows[0].find("self_check_model_mae_mm"), std::string::npos);
  EXPECT_EQ(rows[1].find(",,,"), std::string::npos);                     // the model's row: estimates
  EXPECT_EQ(rows[2].substr(rows[2].size() - 4), ",,,,");                // a baseline's: none
  // Without the self-check the summary says so; the baselines then get every sample, so nearest
  // fill differs from the checked run's, which got the samples the network got.
  auto plain_source = synthetic_source();
  const auto plain = Evaluator(tiny_pipeline(), options_with({"nearest"})).run(*plain_source);
  EXPECT_FALSE(plain.self_check.has_value());
  for (size_t i = 0; i < s.records.size(); ++i) {
    if (s.records[i].method != "nearest") continue;
    EXPECT_NE(s.records[i].metrics.mae, plain.records[i].metrics.mae) << i;
  }
}

// With the nearest fallback the published depth is nearest fill on the frames the network loses,
// but the truth is still asked of the network's own depth: every frame truly worse, as the verdict
// says, and the records keep both errors.
TEST(Evaluator, TheSelfCheckTruthJudgesTheNetworkAlsoWhereTheFallbackReplacedIt) {
  pipeline::CompletionPipeline guarded(self_checked_options(pipeline::Fallback::kNearest));
  auto source = synthetic_source();
  const auto s = Evaluator(guarded, options_with({"nearest"})).run(*source);
  ASSERT_TRUE(s.self_check.has_value());
  EXPECT_EQ(s.self_check->fallback_frames, kFrames);
  EXPECT_EQ(s.self_check->model_worse_frames, kFrames);
  EXPECT_EQ(s.self_check->truly_worse_frames, kFrames);
  EXPECT_DOUBLE_EQ(s.self_check->verdict_agreement, 1.0);
  int64_t models = 0;
  for (const auto& r : s.records) {
    if (r.method != "model") continue;
    ++models;
    ASSERT_TRUE(r.self_check.fallback_used);
    // The truth's two sides: the network's own depth above nearest fill from the samples it got (the
    // baseline's), and the published fill, from every sample, below it.
    const auto nearest = std::find_if(s.records.begin(), s.records.end(), [&](const FrameRecord& q) {
      return q.index == r.index && q.method == "nearest";
    });
    ASSERT_NE(nearest, s.records.end());
    EXPECT_GT(r.network_metrics.mae, nearest->metrics.mae);
    EXPECT_LT(r.metrics.mae, nearest->metrics.mae);
  }
  EXPECT_EQ(models, kFrames);
}

// A frame source whose frames carry a recorded completion: the ground truth plus 1 mm.
class RecordedSource : public FrameSource {
 public:
  RecordedSource() : inner_(synthetic_source()) {}
  std::optional<EvalFrame> next() override {
    auto frame = inner_->next();
    if (frame) frame->recorded_depth_mm = torch::where(frame->gt_depth_mm > 0, frame->gt_depth_mm + 1.0f,
                                                       torch::zeros_like(frame->gt_depth_mm));
    return frame;
  }
  std::string describe() const override { return "recorded synthetic"; }
  std::string recorded_name() const override { return "recorded test"; }

 private:
  std::unique_ptr<FrameSource> inner_;
};

// A recording was completed from the source's own samples, all but the self-check's held-out ones
// where the node ran it: the baselines get exactly those samples, and the evaluator's own
// sampling (--points) is refused.
TEST(Evaluator, ARecordingsBaselinesGetTheSamplesItWasCompletedFrom) {
  const auto p = self_checked_options();  // the self-check on, as the nodelet's configuration has it
  pipeline::CompletionPipeline checked(p);
  {
    RecordedSource source;
    EXPECT_THROW(Evaluator(checked, options_with({"nearest"}, 200)).run(source), EvalError);
  }
  RecordedSource source;
  const auto s = Evaluator(checked, options_with({"nearest"}, 0)).run(source);
  EXPECT_FALSE(s.self_check.has_value());  // a recording has no verdicts to judge
  auto frames = synthetic_source();
  int64_t compared = 0;
  for (const auto& r : s.records) {
    if (r.method != "nearest") continue;
    const auto frame = frames->next();
    ASSERT_TRUE(frame.has_value());
    const auto sparse = frame->input.sparse_depth_mm.unsqueeze(0);
    const auto split = pipeline::split_for_self_check(sparse, p.self_check);
    ASSERT_GT(split.held_count, 0);
    const auto expected = compute_depth_metrics(data::nearest_fill(split.kept_mm)[0], frame->gt_depth_mm);
    EXPECT_NEAR(r.metrics.mae, expected.mae, 1e-9);
    EXPECT_NE(r.metrics.mae, compute_depth_metrics(data::nearest_fill(sparse)[0], frame->gt_depth_mm).mae);
    ++compared;
  }
  EXPECT_EQ(compared, kFrames);
}

}  // namespace
}  // namespace endoddc::eval
