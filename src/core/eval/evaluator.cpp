#include "endoddc/eval/evaluator.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <utility>

#include <nlohmann/json.hpp>

#include "endoddc/common/depth_constants.h"
#include "endoddc/data/baselines.h"
#include "endoddc/data/data_error.h"
#include "endoddc/data/h5_list_dataset.h"
#include "endoddc/data/image_folder_dataset.h"
#include "endoddc/data/random.h"
#include "endoddc/data/sparse_sampling.h"
#include "endoddc/data/triangulated_fill.h"
#include "endoddc/eval/depth_panel.h"
#include "endoddc/eval/rank_correlation.h"
#include "endoddc/eval/sequence_plots.h"
#include "endoddc/io/config_error.h"
#include "endoddc/pipeline/device.h"
#include "endoddc/pipeline/input_error.h"
#include "endoddc/pipeline/projection.h"

namespace endoddc::eval {

namespace fs = std::filesystem;
using Json = nlohmann::ordered_json;

namespace {

constexpr const char* kModelMethod = "model";
// The error strip: this many frames, each at most this wide.
constexpr size_t kStripFrames = 8;
constexpr int64_t kStripTileWidth = 160;
constexpr size_t kMaxIdChars = 80;

using Clock = std::chrono::steady_clock;

double elapsed_ms(Clock::time_point since) {
  return std::chrono::duration<double, std::milli>(Clock::now() - since).count();
}

// A baseline maps sparse depth [1,H,W] mm to dense depth [1,H,W] mm.
torch::Tensor run_baseline(const std::string& name, const torch::Tensor& sparse_1hw) {
  if (name == "nearest") return data::nearest_fill(sparse_1hw);
  if (name == "linear") return data::linear_fill(sparse_1hw);
  return data::ip_basic_fill(sparse_1hw, data::ip_basic_options_for(sparse_1hw));
}

// The GT as [H,W] float32 CPU, or why it cannot be used.
std::optional<std::string> prepare_gt(const EvalFrame& frame, torch::Tensor& gt_hw) {
  const auto& gt = frame.gt_depth_mm;
  if (!gt.defined()) return "no ground truth";
  if (!gt.is_floating_point()) return "ground truth is not floating point";
  torch::Tensor hw = gt.dim() == 3 && gt.size(0) == 1 ? gt[0] : gt;
  if (hw.dim() != 2) {
    std::ostringstream s;
    s << "ground truth must be [H,W], got " << gt.sizes();
    return s.str();
  }
  const auto& image = frame.input.image;
  if (image.defined() && image.dim() >= 2 && (image.size(0) != hw.size(0) || image.size(1) != hw.size(1))) {
    return "ground truth " + std::to_string(hw.size(0)) + "x" + std::to_string(hw.size(1)) + " differs from the image's " +
           std::to_string(image.size(0)) + "x" + std::to_string(image.size(1));
  }
  gt_hw = hw.to(torch::kCPU, torch::kFloat32).contiguous();
  return std::nullopt;
}

// The frame's image as [3,H,W] float RGB in [0,1] on the ground truth's grid, for a sensor model
// that looks at it.
torch::Tensor sensor_rgb(const pipeline::CompletionInput& input, int64_t height, int64_t width) {
  const auto& image = input.image;
  if (!image.defined() || image.size(0) != height || image.size(1) != width) {
    throw EvalError("evaluator: the stereo-like sensor needs the frame's image on the ground truth's grid");
  }
  auto rgb = image.dim() == 2 ? image.unsqueeze(2).expand({height, width, 3}) : image;
  rgb = rgb.permute({2, 0, 1}).to(torch::kFloat32) / 255.0;
  if (input.channel_order == pipeline::ChannelOrder::kBgr) rgb = rgb.flip(0);
  return rgb.contiguous();
}

// The sparse depth the pipeline was given, as [H,W] mm on the image grid (for the baselines).
torch::Tensor sparse_image(const pipeline::CompletionInput& input, int64_t height, int64_t width) {
  if (input.sparse_depth_mm.defined()) {
    const auto& s = input.sparse_depth_mm;
    return (s.dim() == 3 ? s[0] : s).to(torch::kCPU, torch::kFloat32).contiguous();
  }
  return pipeline::project_points(input.sparse_points_mm.to(torch::kCPU, torch::kFloat32), input.K, height, width);
}

std::string shape_text(const torch::Tensor& t) {
  std::ostringstream out;
  out << t.sizes();
  return out.str();
}

// A recorded completion as the pipeline would have returned it: valid where positive and finite,
// the whole frame supported, no timings. Returns why it cannot be used, if so.
std::optional<std::string> recorded_completion(const EvalFrame& frame, const pipeline::CompletionInput& input,
                                               const torch::Tensor& gt, const pipeline::SelfCheckOptions& check,
                                               pipeline::CompletionResult& out) {
  const auto depth = frame.recorded_depth_mm.to(torch::kCPU, torch::kFloat32);
  if (depth.dim() != 2 || depth.sizes() != gt.sizes()) {
    return "recorded depth " + shape_text(depth) + " does not match the ground truth " + shape_text(gt);
  }
  out.valid = torch::isfinite(depth) & (depth > kValidDepthThresholdMm);
  out.depth_mm = torch::where(out.valid, depth, torch::zeros_like(depth));
  out.supported = torch::ones_like(out.valid);
  out.network_depth_mm = out.depth_mm;
  out.network_valid = out.valid;
  out.K = input.K;
  out.sparse_depth_mm = sparse_image(input, gt.size(0), gt.size(1));
  out.sparse_count = (out.sparse_depth_mm > kValidDepthThresholdMm).sum().item<int64_t>();
  // The node completed from the samples its self-check kept; the split is a function of the frame
  // and the options, so the same configuration reproduces it here.
  const auto split = pipeline::split_for_self_check(out.sparse_depth_mm.unsqueeze(0), check);
  if (split.held_count > 0) out.held_out = split.held[0];
  out.sparse_used = out.sparse_count - split.held_count;
  return std::nullopt;
}

// The image as the panel takes it: RGB order.
torch::Tensor panel_rgb(const pipeline::CompletionInput& input) {
  const auto& image = input.image;
  if (image.dim() == 3 && input.channel_order == pipeline::ChannelOrder::kBgr) return image.flip({2});
  return image;
}

Json metrics_json(const DepthMetrics& m) {
  Json j = Json::object();
  const auto values = m.as_array();
  for (size_t i = 0; i < values.size(); ++i) j[metric_keys()[i]] = values[i];
  return j;
}

Json latency_json(const LatencyStats& l) {
  return {{"median", l.median_ms}, {"p90", l.p90_ms}, {"p99", l.p99_ms},
          {"mean", l.mean_ms},     {"max", l.max_ms}, {"count", l.count}};
}

// The headline metrics beside the full set, under the same keys for the model and the baselines.
void put_metrics(Json& j, const MethodSummary& m) {
  j["rmse_mm"] = m.metrics.rmse;
  j["mae_mm"] = m.metrics.mae;
  j["rel"] = m.metrics.rel;
  j["delta1"] = m.metrics.delta_1_25;
  j["metrics"] = metrics_json(m.metrics);
}

Json summary_block(const EvalSummary& s) {
  Json j = Json::object();
  j["source"] = s.source;
  j["model"] = s.model;
  j["sampling"] = s.sampling;
  j["device"] = s.device;
  j["precision"] = s.precision;
  j["points"] = s.points;
  j["pattern"] = s.pattern;
  j["seed"] = s.seed;
  j["frames"] = s.frames;
  j["skipped"] = static_cast<int64_t>(s.skipped.size());
  Json skipped = Json::array();
  for (const auto& k : s.skipped) skipped.push_back({{"index", k.index}, {"id", k.id}, {"reason", k.reason}});
  j["skipped_frames"] = skipped;
  put_metrics(j, s.model_summary);
  j["coverage"] = s.coverage;
  j["latency_ms"] = latency_json(s.model_summary.latency);
  Json stages = Json::object();
  for (size_t i = 0; i < pipeline::kPipelineStageCount; ++i) {
    stages[pipeline::stage_name(static_cast<pipeline::PipelineStage>(i))] = s.stage_latency[i].median_ms;
  }
  j["stage_latency_median_ms"] = stages;
  j["sparse_count"] = s.sparse_count;
  j["sparse_residual_mm"] = {{"median", s.sparse_residual_median_mm}, {"p90", s.sparse_residual_p90_mm}};
  j["peak_host_memory_mb"] = s.peak_host_memory_mb;
  j["peak_device_memory_mb"] = s.peak_device_memory_mb >= 0 ? Json(s.peak_device_memory_mb) : Json(nullptr);
  if (s.self_check) {
    const auto& c = *s.self_check;
    j["self_check"] = {{"checked_frames", c.checked_frames},
                       {"model_worse_frames", c.model_worse_frames},
                       {"truly_worse_frames", c.truly_worse_frames},
                       {"verdict_agreement", c.verdict_agreement},
                       {"mae_rank_correlation", c.mae_rank_correlation},
                       {"fallback_frames", c.fallback_frames}};
  } else {
    j["self_check"] = nullptr;
  }
  Json baselines = Json::object();
  for (const auto& b : s.baselines) {
    Json bj = Json::object();
    put_metrics(bj, b);
    bj["latency_ms"] = latency_json(b.latency);
    baselines[b.name] = bj;
  }
  j["baselines"] = baselines;
  Json panels = Json::array();
  for (const auto& p : s.panel_files) panels.push_back(fs::path(p).filename().string());
  j["panels"] = panels;
  Json plots = Json::array();
  for (const auto& p : s.plot_files) plots.push_back(fs::path(p).filename().string());
  j["plots"] = plots;
  return j;
}

std::string csv_field(const std::string& text) {
  if (text.find_first_of(",\"\n\r") == std::string::npos) return text;
  std::string quoted = "\"";
  for (char c : text) {
    if (c == '"') quoted += '"';
    quoted += c;
  }
  return quoted + "\"";
}

std::string number(double v) {
  char buf[40];
  std::snprintf(buf, sizeof(buf), "%.10g", v);
  return buf;
}

void write_text_file(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) throw EvalError(path + ": cannot open for writing");
  out << text;
  out.close();
  if (!out) throw EvalError(path + ": write failed");
}

void create_folder(const std::string& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec || !fs::is_directory(dir)) throw EvalError(dir + ": cannot create folder" + (ec ? ": " + ec.message() : ""));
}

// Everything one evaluated frame contributes.

}  // namespace

FrameSource::~FrameSource() = default;

// --- DatasetFrameSource ------------------------------------------------------------------------

DatasetFrameSource::DatasetFrameSource(GetSample get, size_t size, std::string description, int64_t max_frames)
    : get_(std::move(get)),
      size_(max_frames > 0 ? std::min(size, static_cast<size_t>(max_frames)) : size),
      description_(std::move(description)) {
  if (size_ < size) description_ += ", first " + std::to_string(size_) + " of " + std::to_string(size) + " frames";
  else description_ += ", " + std::to_string(size_) + " frames";
}

std::optional<EvalFrame> DatasetFrameSource::next() {
  if (next_ >= size_) return std::nullopt;
  return to_eval_frame(get_(next_++));
}

std::string DatasetFrameSource::describe() const { return description_; }

EvalFrame DatasetFrameSource::to_eval_frame(const data::DepthSample& sample) {
  data::check_sample(sample);
  EvalFrame frame;
  frame.input.image = (sample.rgb * 255.0).round().clamp(0, 255).to(torch::kUInt8).permute({1, 2, 0}).contiguous();
  frame.input.channel_order = pipeline::ChannelOrder::kRgb;
  frame.input.K = sample.K;
  frame.input.sparse_depth_mm = sample.sparse_depth_mm[0].contiguous();
  frame.gt_depth_mm = sample.gt_depth_mm[0].contiguous();
  frame.id = sample.id;
  return frame;
}

std::unique_ptr<FrameSource> make_dataset_source(const std::string& dir, const std::string& format, int64_t max_frames) {
  if (format != "c3vd" && format != "stereomis" && format != "h5") {
    throw io::ConfigError("unknown data format '" + format + "' (c3vd, h5, stereomis)");
  }
  std::error_code ec;
  if (!fs::exists(dir, ec)) throw data::DataError(dir, "no such file or folder");
  if (format == "h5") {
    const fs::path split = fs::is_directory(dir, ec) ? fs::path(dir) / "split.json" : fs::path(dir);
    if (!fs::is_regular_file(split, ec)) {
      throw data::DataError(split.string(),
                            "no split file (expected split.json with a \"test\" list, as endoddc_synth --format h5 "
                            "writes)");
    }
    data::H5ListDataset dataset(split.string(), "test");
    return std::make_unique<DatasetFrameSource>(std::move(dataset), "h5 split " + split.string() + " [test]",
                                                max_frames);
  }
  if (!fs::is_directory(dir, ec)) throw data::DataError(dir, "not a folder");
  // endoddc_synth writes train/ val/ test/ beside each other; evaluating all three would mix
  // training frames into the test figures.
  const fs::path test = fs::path(dir) / "test";
  const std::string root = fs::is_directory(test, ec) ? test.string() : dir;
  data::ImageFolderDataset dataset(root, format == "c3vd" ? data::FolderFormat::c3vd() : data::FolderFormat::stereomis());
  return std::make_unique<DatasetFrameSource>(std::move(dataset), format + " folder " + root, max_frames);
}

// --- options, names ----------------------------------------------------------------------------

const std::vector<std::string>& baseline_names() {
  static const std::vector<std::string> kNames{"nearest", "ip_basic", "linear"};
  return kNames;
}

void EvaluatorOptions::validate() const {
  if (points < 0) throw EvalError("evaluator: points must be >= 0 (0 = the source's own sparse input)");
  if (panel_frames < 0) throw EvalError("evaluator: panel_frames must be >= 0");
  std::set<std::string> seen;
  for (const auto& b : baselines) {
    const auto& known = baseline_names();
    if (std::find(known.begin(), known.end(), b) == known.end())
      throw EvalError("evaluator: unknown baseline '" + b + "' (nearest, ip_basic, linear)");
    if (!seen.insert(b).second) throw EvalError("evaluator: baseline '" + b + "' given twice");
  }
}

const std::array<const char*, 11>& metric_keys() {
  static const std::array<const char*, 11> kKeys{"rmse_mm", "mae_mm", "irmse_per_mm", "imae_per_mm",
                                                 "rel",     "delta1", "delta2",       "delta3",
                                                 "delta1_02", "delta1_05", "delta1_10"};
  return kKeys;
}

const std::vector<std::string>& frames_csv_columns() {
  static const std::vector<std::string> kColumns = [] {
    std::vector<std::string> c{"index", "id", "method"};
    for (const char* k : metric_keys()) c.emplace_back(k);
    c.insert(c.end(), {"coverage", "latency_ms", "sparse_count", "self_check_model_mae_mm",
                       "self_check_nearest_mae_mm", "fallback", "network_mae_mm"});
    return c;
  }();
  return kColumns;
}

std::string sanitize_id(const std::string& id) {
  std::string out;
  for (char c : id) {
    const bool keep = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '.' ||
                      c == '_' || c == '-';
    out += keep ? c : '_';
  }
  if (out.size() > kMaxIdChars) out = out.substr(out.size() - kMaxIdChars);
  return out.empty() ? "frame" : out;
}

std::string panel_file_name(int64_t index, const std::string& id) {
  std::string stem = id;
  for (const char* ext : {".png", ".jpg", ".jpeg", ".tif", ".tiff", ".h5"}) {
    const std::string e = ext;
    if (stem.size() > e.size() && stem.compare(stem.size() - e.size(), e.size(), e) == 0) {
      stem.resize(stem.size() - e.size());
      break;
    }
  }
  char prefix[32];
  std::snprintf(prefix, sizeof(prefix), "%04lld_", static_cast<long long>(index));
  return prefix + sanitize_id(stem) + ".png";
}

// --- reports -----------------------------------------------------------------------------------

void write_summary_json(const std::string& path, const EvalSummary& main, const std::vector<SweepPoint>& sweep) {
  Json j = summary_block(main);
  if (!sweep.empty()) {
    Json blocks = Json::object();
    for (const auto& point : sweep) blocks[std::to_string(point.points)] = summary_block(point.summary);
    j["sweep"] = blocks;
  }
  write_text_file(path, j.dump(2) + "\n");
}

void write_frames_csv(const std::string& path, const EvalSummary& summary) {
  std::string text;
  const auto& columns = frames_csv_columns();
  for (size_t i = 0; i < columns.size(); ++i) text += (i ? "," : "") + columns[i];
  text += "\n";
  for (const auto& r : summary.records) {
    text += std::to_string(r.index) + "," + csv_field(r.id) + "," + csv_field(r.method);
    for (double v : r.metrics.as_array()) text += "," + number(v);
    text += "," + number(r.coverage) + "," + number(r.latency_ms) + "," + std::to_string(r.sparse_count);
    const auto& c = r.self_check;
    text += c.checked ? "," + number(c.model_mae_mm) + "," + number(c.nearest_mae_mm) + "," +
                            (c.fallback_used ? "1" : "0") + "," + number(r.network_metrics.mae)
                      : std::string(",,,,");
    text += "\n";
  }
  write_text_file(path, text);
}

// --- Evaluator ---------------------------------------------------------------------------------

namespace {

// The self-check's verdicts and estimates against the truth, over the checked frames.
SelfCheckSummary summarize_self_check(const std::vector<FrameRecord>& records, const std::vector<std::string>& baselines) {
  SelfCheckSummary summary;
  const bool has_nearest = std::find(baselines.begin(), baselines.end(), "nearest") != baselines.end();
  std::map<int64_t, double> nearest_mae;  // by frame index
  for (const auto& r : records) {
    if (r.method == "nearest") nearest_mae[r.index] = r.metrics.mae;
  }
  std::vector<double> estimated, truth;
  int64_t agree = 0, truly_worse = 0;
  for (const auto& r : records) {
    if (r.method != kModelMethod || !r.self_check.checked) continue;
    ++summary.checked_frames;
    if (r.self_check.model_worse) ++summary.model_worse_frames;
    if (r.self_check.fallback_used) ++summary.fallback_frames;
    // The network's own depth, also where the fallback published nearest fill instead, in the
    // verdict's metric; nearest fill from the same samples the network got.
    estimated.push_back(r.self_check.model_mae_mm);
    truth.push_back(r.network_metrics.mae);
    if (has_nearest) {
      const bool worse = r.network_metrics.mae > nearest_mae.at(r.index);
      truly_worse += worse ? 1 : 0;
      agree += worse == r.self_check.model_worse ? 1 : 0;
    }
  }
  if (has_nearest) {
    summary.truly_worse_frames = truly_worse;
    if (summary.checked_frames > 0) summary.verdict_agreement = static_cast<double>(agree) / summary.checked_frames;
  }
  if (estimated.size() >= 2) summary.mae_rank_correlation = spearman_rank_correlation(estimated, truth);
  return summary;
}

}  // namespace

Evaluator::Evaluator(pipeline::CompletionPipeline& pipeline, EvaluatorOptions options)
    : pipeline_(pipeline), options_(std::move(options)) {
  options_.validate();
}

namespace {

// metrics_over_time.png and error_strip.png of a run (their paths go into s.plot_files).
void write_sequence_plots(EvalSummary& s, const EvaluatorOptions& o, const std::vector<torch::Tensor>& strip_maps,
                          const std::vector<std::string>& strip_labels) {
  bool stamped = false;
  for (const auto& r : s.records) stamped = stamped || r.stamp_s != 0.0;
  std::vector<PlotSeries> series;
  std::vector<std::string> names{kModelMethod};
  names.insert(names.end(), o.baselines.begin(), o.baselines.end());
  for (const auto& name : names) {
    PlotSeries curve{name, {}, {}};
    for (const auto& r : s.records) {
      if (r.method != name) continue;
      curve.x.push_back(stamped ? r.stamp_s : static_cast<double>(r.index));
      curve.y.push_back(r.metrics.rmse);
    }
    series.push_back(std::move(curve));
  }
  const auto plot = (fs::path(o.out_dir) / "metrics_over_time.png").string();
  write_panel_png(plot, render_line_plot(series, "RMSE per frame (mm)", stamped ? "stamp (s)" : "frame", "mm"));
  s.plot_files.push_back(plot);
  std::vector<torch::Tensor> maps;
  std::vector<std::string> labels;
  for (const auto i : evenly_spaced(strip_maps.size(), kStripFrames)) {
    maps.push_back(strip_maps[i]);
    labels.push_back(strip_labels[i]);
  }
  if (maps.empty()) return;
  const auto strip = (fs::path(o.out_dir) / "error_strip.png").string();
  write_panel_png(strip, render_error_strip(maps, labels));
  s.plot_files.push_back(strip);
}


// --- one run: scoring a frame, accumulating, reporting -------------------------------------------

// Every method's completion of one frame and its scores, judged on the same pixels.
struct FrameOutcome {
  pipeline::CompletionInput input;            // what the pipeline got (the evaluator's samples)
  pipeline::CompletionResult completion;
  torch::Tensor gt;                           // [H,W] mm
  torch::Tensor sparse_hw;                    // [H,W] mm, what the pipeline and the baselines got
  torch::Tensor eval_mask;                    // [H,W] bool, valid GT the network sees
  double coverage = 0.0;                      // share of eval_mask the model's output covers
  std::vector<torch::Tensor> baseline_depth;  // [H,W] mm each
  std::vector<FrameRecord> records;           // model first
};

// The frame's sparse input as the evaluator measures it: its own samples (seeded by the frame's
// index alone, so a frame gets the same samples in any run or subset), or the source's.
pipeline::CompletionInput evaluated_input(const EvaluatorOptions& o, const EvalFrame& frame, int64_t index,
                                          const torch::Tensor& gt, const torch::Tensor& gt_valid) {
  pipeline::CompletionInput input = frame.input;
  if (o.points <= 0) return input;
  data::Rng rng(data::mix_seed(o.seed, static_cast<uint64_t>(index)));
  data::DepthSample truth;
  truth.gt_depth_mm = torch::where(gt_valid, gt, torch::zeros_like(gt)).unsqueeze(0);
  const auto sensor = data::sensor_for_count(o.sensor, o.points, gt.size(0), gt.size(1));
  // Only a stereo-like sensor looks at the image (texture, highlights).
  if (sensor.pattern == data::SparsePattern::kStereo) truth.rgb = sensor_rgb(input, gt.size(0), gt.size(1));
  input.sparse_depth_mm = data::simulate_sparse_depth(truth, sensor, rng)[0].contiguous();
  input.sparse_points_mm = torch::Tensor();
  return input;
}

// Scores one frame into `out`; returns why the frame is skipped instead.
std::optional<std::string> score_frame(pipeline::CompletionPipeline& pipeline, const EvaluatorOptions& o,
                                       const EvalFrame& frame, int64_t index, FrameOutcome& out) {
  if (auto problem = prepare_gt(frame, out.gt)) return problem;
  const auto& gt = out.gt;
  const auto gt_valid = torch::isfinite(gt) & (gt > kValidDepthThresholdMm);  // [H,W]
  const auto gt_count = gt_valid.sum().item<int64_t>();
  if (gt_count == 0) return std::string("no valid ground-truth pixel");
  out.input = evaluated_input(o, frame, index, gt, gt_valid);
  if (frame.recorded_depth_mm.defined()) {
    if (auto problem = recorded_completion(frame, out.input, gt, pipeline.options().self_check, out.completion)) {
      return problem;
    }
  } else {
    try {
      out.completion = pipeline.complete(out.input);
    } catch (const pipeline::InputError& e) {
      return std::string(e.what());
    }
  }
  const auto& c = out.completion;
  // The baselines get the samples the network got (points projected once, by the pipeline): all
  // of them but the self-check's held-out ones.
  out.sparse_hw = c.held_out.defined() ? c.sparse_depth_mm.masked_fill(c.held_out, 0.0f) : c.sparse_depth_mm;
  // Every method is judged on the valid GT the network sees (a crop's cut-off is nobody's
  // error); where the completion is invalid (out of its depth range) its depth is 0 and counts
  // as wrong, so a model cannot improve its figures by refusing pixels.
  out.eval_mask = gt_valid & c.supported.to(torch::kCPU, torch::kBool);
  const auto eval_count = out.eval_mask.sum().item<int64_t>();
  if (eval_count == 0) {
    return "the network sees none of the " + std::to_string(gt_count) + " valid ground-truth pixels";
  }
  // Zeroing the GT outside the common mask makes compute_depth_metrics judge every method on
  // exactly these pixels.
  const auto gt_eval = torch::where(out.eval_mask, gt, torch::zeros_like(gt));
  out.coverage = (out.eval_mask & c.valid.to(torch::kCPU, torch::kBool)).sum().item<double>() /
                 static_cast<double>(eval_count);
  FrameRecord model{index, frame.id, kModelMethod,
                     compute_depth_metrics(c.depth_mm.to(torch::kCPU, torch::kFloat32), gt_eval), out.coverage,
                     c.timings.total_ms, c.sparse_count, c.self_check, frame.stamp_s, {}};
  model.network_metrics = c.self_check.fallback_used
                              ? compute_depth_metrics(c.network_depth_mm.to(torch::kCPU, torch::kFloat32), gt_eval)
                              : model.metrics;
  out.records.push_back(std::move(model));
  for (const auto& name : o.baselines) {
    const auto started = Clock::now();
    auto dense = run_baseline(name, out.sparse_hw.unsqueeze(0))[0];
    const double ms = elapsed_ms(started);
    auto metrics = compute_depth_metrics(dense, gt_eval);
    out.records.push_back({index, frame.id, name, metrics, out.coverage, ms, c.sparse_count, {}, frame.stamp_s,
                           metrics});
    out.baseline_depth.push_back(std::move(dense));
  }
  return std::nullopt;
}

// The sums of a run over its evaluated frames, turned into the summary's means at the end.
class RunTotals {
 public:
  explicit RunTotals(size_t methods) : metrics_(methods), latency_(methods) {}

  void add(const FrameOutcome& out) {
    for (size_t m = 0; m < metrics_.size(); ++m) {
      metrics_[m].add(out.records[m].metrics);
      latency_[m].push_back(out.records[m].latency_ms);
    }
    const auto& c = out.completion;
    for (size_t i = 0; i < pipeline::kPipelineStageCount; ++i) stage_ms_[i].push_back(c.timings.stage_ms[i]);
    coverage_ += out.coverage;
    sparse_ += static_cast<double>(c.sparse_count);
    residual_median_ += c.residual.median_abs_mm;
    residual_p90_ += c.residual.p90_abs_mm;
  }

  // Fills the summary's means over s.frames frames.
  void finish(EvalSummary& s, const std::vector<std::string>& baselines) const {
    const double n = static_cast<double>(s.frames);
    s.model_summary = {kModelMethod, metrics_[0].mean(), summarize_latency(latency_[0])};
    for (size_t b = 0; b < baselines.size(); ++b) {
      s.baselines.push_back({baselines[b], metrics_[1 + b].mean(), summarize_latency(latency_[1 + b])});
    }
    for (size_t i = 0; i < pipeline::kPipelineStageCount; ++i) s.stage_latency[i] = summarize_latency(stage_ms_[i]);
    s.coverage = coverage_ / n;
    s.sparse_count = sparse_ / n;
    s.sparse_residual_median_mm = residual_median_ / n;
    s.sparse_residual_p90_mm = residual_p90_ / n;
  }

 private:
  std::vector<MetricsAccumulator> metrics_;
  std::vector<std::vector<double>> latency_;
  std::array<std::vector<double>, pipeline::kPipelineStageCount> stage_ms_;
  double coverage_ = 0.0, sparse_ = 0.0, residual_median_ = 0.0, residual_p90_ = 0.0;
};

// The images of a run's report: a strip of error maps (which frames it shows is known at the end)
// and the panels of the first frames.
class RunImages {
 public:
  RunImages(const EvaluatorOptions& o) : o_(o) {}

  void add(int64_t index, const EvalFrame& frame, const FrameOutcome& out, EvalSummary& s) {
    const auto& c = out.completion;
    const auto& gt = out.gt;
    const int64_t stride = std::max<int64_t>(1, (gt.size(1) + kStripTileWidth - 1) / kStripTileWidth);
    const auto error = (c.depth_mm.to(torch::kCPU, torch::kFloat32) - gt).abs();
    const auto shown = torch::where(out.eval_mask, error, torch::full_like(error, std::nan("")));
    strip_maps_.push_back(shown.slice(0, 0, c10::nullopt, stride).slice(1, 0, c10::nullopt, stride).contiguous());
    strip_labels_.push_back("#" + std::to_string(index));
    if (static_cast<int64_t>(s.panel_files.size()) >= o_.panel_frames) return;
    DepthPanelInput panel;
    panel.rgb = panel_rgb(out.input);
    panel.sparse_depth_mm = out.sparse_hw;
    panel.prediction = {kModelMethod, c.depth_mm, c.valid};
    panel.gt_depth_mm = gt;
    for (size_t b = 0; b < o_.baselines.size(); ++b) panel.extras.push_back({o_.baselines[b], out.baseline_depth[b], {}});
    const auto path = (fs::path(o_.out_dir) / "panels" / panel_file_name(index, frame.id)).string();
    write_panel_png(path, render_depth_panel(panel));
    s.panel_files.push_back(path);
  }

  // frames.csv, the plots and summary.json.
  void write_report(EvalSummary& s) const {
    if (o_.write_csv) {
      s.frames_csv = (fs::path(o_.out_dir) / "frames.csv").string();
      write_frames_csv(s.frames_csv, s);
    }
    write_sequence_plots(s, o_, strip_maps_, strip_labels_);
    s.summary_json = (fs::path(o_.out_dir) / "summary.json").string();
    write_summary_json(s.summary_json, s);
  }

 private:
  const EvaluatorOptions& o_;
  std::vector<torch::Tensor> strip_maps_;
  std::vector<std::string> strip_labels_;
};

}  // namespace

EvalSummary Evaluator::run(FrameSource& source) {
  torch::NoGradGuard no_grad;
  const auto& o = options_;
  EvalSummary s;
  s.source = source.describe();
  s.model = pipeline_.model_name();
  s.sampling = pipeline::describe_sampling(pipeline_.model_options());
  if (!source.recorded_name().empty()) {
    // The recording was completed from the source's own samples; the evaluator's would not match.
    if (o.points > 0) {
      throw EvalError("a recorded completion (" + source.recorded_name() +
                      ") is judged on the samples it was made from; evaluator option 'points' must be 0, got " +
                      std::to_string(o.points));
    }
    s.model = source.recorded_name();
    s.sampling = "as recorded";
  }
  s.device = pipeline_.device().str();
  s.precision = pipeline::to_string(pipeline_.precision());
  s.points = o.points;
  s.seed = o.seed;
  s.pattern = data::to_string(o.sensor.pattern);
  const bool files = !o.out_dir.empty();
  if (files) create_folder(o.out_dir);
  pipeline::reset_device_peak_memory(pipeline_.device());

  RunTotals totals(1 + o.baselines.size());
  RunImages images(o);
  int64_t index = 0;
  for (auto frame = source.next(); frame; frame = source.next(), ++index) {
    FrameOutcome out;
    if (auto problem = score_frame(pipeline_, o, *frame, index, out)) {
      s.skipped.push_back({index, frame->id, std::move(*problem)});
      if (o.progress) o.progress(index, frame->id, false);
      continue;
    }
    totals.add(out);
    s.records.insert(s.records.end(), out.records.begin(), out.records.end());
    ++s.frames;
    if (files) images.add(index, *frame, out, s);
    if (o.progress) o.progress(index, frame->id, true);
  }

  for (const auto& k : source.skips()) s.skipped.push_back({-1, k.id, k.reason});
  if (s.frames == 0) {
    std::string why = index == 0 && s.skipped.empty() ? "the source yielded no frame"
                                 : std::to_string(index) + " frames read, all skipped (first: frame " +
                                       std::to_string(s.skipped.front().index) + " '" + s.skipped.front().id +
                                       "': " + s.skipped.front().reason + ")";
    throw EvalError("no frame evaluated from " + s.source + ": " + why);
  }
  totals.finish(s, o.baselines);
  s.peak_host_memory_mb = pipeline::peak_host_memory_mb();
  s.peak_device_memory_mb = pipeline::device_peak_memory_mb(pipeline_.device());
  if (pipeline_.options().self_check.enabled && source.recorded_name().empty()) {
    s.self_check = summarize_self_check(s.records, o.baselines);
  }
  if (files) images.write_report(s);
  return s;
}

// --- sweep -------------------------------------------------------------------------------------

SweepResult run_sweep(pipeline::CompletionPipeline& pipeline, const EvaluatorOptions& options,
                      const FrameSourceFactory& source_factory, const std::vector<int64_t>& counts) {
  if (counts.empty()) throw EvalError("sweep: no point counts given");
  std::set<int64_t> seen;
  for (const auto n : counts) {
    if (n <= 0) throw EvalError("sweep: point counts must be positive, got " + std::to_string(n));
    if (!seen.insert(n).second) throw EvalError("sweep: point count " + std::to_string(n) + " given twice");
  }
  options.validate();

  SweepResult result;
  {
    auto source = source_factory();
    result.main = Evaluator(pipeline, options).run(*source);
  }
  for (const auto n : counts) {
    if (n == options.points) {
      result.sweep.push_back({n, result.main});
      continue;
    }
    EvaluatorOptions point_options = options;
    point_options.points = n;
    point_options.out_dir.clear();  // one frames.csv and one set of panels: the main run's
    auto source = source_factory();
    result.sweep.push_back({n, Evaluator(pipeline, point_options).run(*source)});
  }
  // The main run already wrote a summary without the sweep; it is replaced only now, so a run
  // stopped half-way still leaves a consistent file.
  if (!options.out_dir.empty()) {
    result.main.summary_json = (fs::path(options.out_dir) / "summary.json").string();
    write_summary_json(result.main.summary_json, result.main, result.sweep);
  }
  return result;
}

}  // namespace endoddc::eval
