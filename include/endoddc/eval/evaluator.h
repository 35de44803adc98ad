// Offline evaluation of a CompletionPipeline over a stream of frames with ground truth
// (DESIGN.md §8): the 11 metrics of NETWORK.md §12.5 for the network and the classical baselines on
// the same sparse input and the same pixels, latency percentiles, peak memory, the sparse
// residual; per-frame CSV, a JSON summary and PNG panels; and a sparsity sweep (Table II of the
// paper: 50 / 500 / 5000 / 50000 points).
//
// Files in EvaluatorOptions::out_dir (nothing is written when it is empty):
//   frames.csv      one row per evaluated frame and method (kFramesCsvColumns)
//   summary.json    see write_summary_json
//   panels/NNNN_<id>.png   depth_panel.h panels of the first panel_frames evaluated frames
//                          (panel_file_name: NNNN = the frame's index in the source)
//   metrics_over_time.png  RMSE per frame of the model and every baseline over the frames' stamps
//                          (over the frame index when the source has no stamps)
//   error_strip.png        the model's error maps of 8 evenly spaced evaluated frames
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <torch/torch.h>

#include "endoddc/data/depth_sample.h"
#include "endoddc/eval/depth_metrics.h"
#include "endoddc/eval/eval_error.h"
#include "endoddc/eval/latency_stats.h"
#include "endoddc/data/sensor_range.h"
#include "endoddc/pipeline/completion_pipeline.h"
#include "endoddc/pipeline/stage_timer.h"

namespace endoddc::eval {

/// One frame to evaluate: what the pipeline gets, and the truth it is judged against.
struct EvalFrame {
  pipeline::CompletionInput input;
  torch::Tensor gt_depth_mm;  ///< [H,W] float32 mm on the image's grid, 0 = invalid
  std::string id;             ///< where it came from (file, bag + stamp); used in reports
  double stamp_s = 0;
  /// A completion recorded elsewhere ([H,W] float32 mm, 0 = invalid; e.g. the nodelet's output in a
  /// bag): judged in place of running the pipeline, beside baselines on the frame's sparse input.
  /// Its latency is not known here (0).
  torch::Tensor recorded_depth_mm;
};

/// A stream of frames (a dataset here; a bag in the ROS layer). ROS-free.
class FrameSource {
 public:
  virtual ~FrameSource();
  /// The next frame, or nullopt at the end. May throw for data that cannot be read (e.g.
  /// data::DataError naming a corrupt file); the evaluator lets that end the run.
  virtual std::optional<EvalFrame> next() = 0;
  /// One line for reports, e.g. "c3vd folder /data/test (120 frames)".
  virtual std::string describe() const = 0;

  /// A frame the source itself could not make (a bag frame without ground truth, say).
  struct Skip {
    std::string id;
    std::string reason;
  };
  /// Those frames so far; the evaluator lists them among its skipped frames (index -1). Default: none.
  virtual std::vector<Skip> skips() const { return {}; }
  /// What produced the frames' recorded_depth_mm (e.g. "recorded /dense_depth/image_rect"), which then
  /// names the "model" method in reports; empty when the pipeline completes the frames. Default: empty.
  virtual std::string recorded_name() const { return ""; }
};

/// Frames of any dataset of data::DepthSample (ImageFolderDataset, H5ListDataset,
/// SyntheticColonDataset), in index order. The RGB [3,H,W] float in [0,1] becomes [H,W,3] uint8
/// RGB (rounded); the sample's sparse depth, K and GT are passed on; the id is the sample's id.
class DatasetFrameSource : public FrameSource {
 public:
  using GetSample = std::function<data::DepthSample(size_t index)>;

  /// `max_frames` <= 0 = all `size` samples.
  DatasetFrameSource(GetSample get, size_t size, std::string description, int64_t max_frames = 0);
  /// Takes the dataset by value (the datasets are cheap to copy or move).
  template <typename Dataset>
  DatasetFrameSource(Dataset dataset, std::string description, int64_t max_frames = 0)
      : DatasetFrameSource(shared_getter(std::move(dataset)), description, max_frames) {}

  std::optional<EvalFrame> next() override;
  std::string describe() const override;
  /// Frames this source yields in all.
  size_t size() const { return size_; }

  /// The EvalFrame of a sample (shared with other sources of DepthSample).
  static EvalFrame to_eval_frame(const data::DepthSample& sample);

 private:
  template <typename Dataset>
  static std::pair<GetSample, size_t> shared_getter(Dataset dataset) {
    const auto size = dataset.size();
    TORCH_CHECK(size.has_value(), "DatasetFrameSource: the dataset has no known size");
    auto held = std::make_shared<Dataset>(std::move(dataset));
    return {[held](size_t index) { return held->get(index); }, *size};
  }
  DatasetFrameSource(std::pair<GetSample, size_t> getter, const std::string& description, int64_t max_frames)
      : DatasetFrameSource(std::move(getter.first), getter.second, description, max_frames) {}

  GetSample get_;
  size_t size_ = 0;
  size_t next_ = 0;
  std::string description_;
};

/// The test frames of a dataset folder:
///   "c3vd", "stereomis": an ImageFolderDataset (FolderFormat::c3vd() / ::stereomis()) over
///       `dir`/test when that folder exists (endoddc_synth writes train/, val/ and test/ splits),
///       else over `dir` itself (searched recursively);
///   "h5": the "test" split of `dir`/split.json (as endoddc_synth --format h5 writes it; file
///       names relative to `dir`), or of `dir` itself when it is a .json split file.
/// The samples carry the reference's sparse input (500 uniform points of the GT, seed 43), used
/// when EvaluatorOptions::points is 0. `max_frames` <= 0 = all.
/// Throws io::ConfigError for an unknown format and data::DataError naming the path for a missing
/// folder, a folder without frames, or a missing or malformed split file.
std::unique_ptr<FrameSource> make_dataset_source(const std::string& dir, const std::string& format, int64_t max_frames);

/// Names of the baselines the evaluator knows: "nearest" (data::nearest_fill), "ip_basic"
/// (data::ip_basic_fill), "linear" (data::linear_fill; not a default: the reference the pipeline's
/// fine detail converges to where samples are dense).
const std::vector<std::string>& baseline_names();

struct EvaluatorOptions {
  /// Sparse samples per frame, drawn uniformly from the valid GT (data::sample_uniform) with an Rng
  /// seeded by mix_seed(seed, frame index): equal runs give equal numbers, whatever the order or
  /// subset of frames. 0 = use the source's own sparse input (depth image or points).
  int64_t points = 500;
  uint64_t seed = 43;
  /// The sensor that measures `points` pixels (data::sensor_for_count): its pattern (uniform, ToF
  /// grid, spot lattice, stereo-like), the pattern's shape and optional noise; the count fields
  /// are set from `points` per frame.
  data::SparseSamplerOptions sensor;
  /// Run on the same sparse depth and judged on the same pixels as the network.
  std::vector<std::string> baselines{"nearest", "ip_basic"};
  std::string out_dir;       ///< empty = no files
  int64_t panel_frames = 4;  ///< the first N evaluated frames get a PNG panel
  bool write_csv = true;
  /// Called after every frame read (index in the source, its id, whether it was evaluated).
  std::function<void(int64_t index, const std::string& id, bool evaluated)> progress;

  /// Throws EvalError for a negative count or an unknown or repeated baseline.
  void validate() const;
};

/// The fields of EvaluatorOptions for io/options_document.h (the progress callback is code, not
/// configuration).
template <typename V>
void visit(V& v, EvaluatorOptions& o) {
  v.field("points", o.points);
  v.field("seed", o.seed);
  visit_child(v, "sensor", o.sensor);
  v.field("baselines", o.baselines);
  v.field("out_dir", o.out_dir);
  v.field("panel_frames", o.panel_frames);
  v.field("write_csv", o.write_csv);
}

/// The metric keys of frames.csv and summary.json, in DepthMetrics::as_array() order:
/// rmse_mm, mae_mm, irmse_per_mm, imae_per_mm, rel, delta1 (δ < 1.25), delta2 (< 1.25²),
/// delta3 (< 1.25³), delta1_02, delta1_05, delta1_10.
const std::array<const char*, 11>& metric_keys();
/// index, id, method, the metric keys, coverage, latency_ms, sparse_count, and the self-check's
/// self_check_model_mae_mm, self_check_nearest_mae_mm, fallback, network_mae_mm (the network's own
/// MAE against GT, also on frames the fallback replaced; empty unless checked; model rows).
const std::vector<std::string>& frames_csv_columns();

/// One method on one frame.
struct FrameRecord {
  int64_t index = 0;  ///< in the source
  std::string id;
  std::string method;  ///< "model" or a baseline name
  DepthMetrics metrics;
  double coverage = 0.0;    ///< share of the evaluated pixels where the completion is valid
  double latency_ms = 0.0;  ///< the pipeline's total, or the baseline's wall time
  int64_t sparse_count = 0; ///< valid sparse samples the pipeline used
  pipeline::SelfCheckResult self_check;  ///< the model's row: the pipeline's verdict on the frame
  double stamp_s = 0.0;     ///< EvalFrame::stamp_s (the plots' time axis)
  /// The network's own depth against GT: = metrics, except on a model row whose published depth is
  /// the self-check's fallback.
  DepthMetrics network_metrics;
};

/// How well the pipeline's self-check (held-out samples) tracked the truth (ground truth) over a
/// run; only when the pipeline ran it. The truth of "worse than nearest fill" is the verdict's
/// question asked of GT in the verdict's metric: the network's own MAE (FrameRecord::
/// network_metrics, so a frame the fallback replaced is judged too) above the "nearest" baseline's
/// on the same frame, both from the samples the network got (that baseline must be evaluated).
struct SelfCheckSummary {
  int64_t checked_frames = 0;
  int64_t model_worse_frames = 0;   ///< frames the self-check found the model worse than nearest fill
  int64_t truly_worse_frames = -1;  ///< frames where it was (vs GT); -1 = no nearest baseline
  double verdict_agreement = -1.0;  ///< share of checked frames where the verdict matched; -1 = unknown
  /// Spearman correlation over checked frames of the self-check's model MAE and the true MAE; 0
  /// with fewer than 2 frames.
  double mae_rank_correlation = 0.0;
  int64_t fallback_frames = 0;
};

struct SkippedFrame {
  int64_t index = 0;
  std::string id;
  std::string reason;  ///< the pipeline's InputError, or why the GT could not be used
};

/// One method over the run.
struct MethodSummary {
  std::string name;
  DepthMetrics metrics;  ///< mean over the evaluated frames
  LatencyStats latency;  ///< per-frame latency
};

struct EvalSummary {
  std::string source;  ///< FrameSource::describe()
  std::string model;   ///< CompletionPipeline::model_name()
  std::string sampling;  ///< the diffusion schedule (pipeline::describe_sampling)
  std::string device;
  std::string precision;
  int64_t points = 0;  ///< EvaluatorOptions::points (0 = the source's own sparse input)
  std::string pattern = "uniform";  ///< EvaluatorOptions::sensor.pattern
  uint64_t seed = 0;
  int64_t frames = 0;  ///< evaluated
  std::vector<SkippedFrame> skipped;
  MethodSummary model_summary;          ///< name "model"; latency = timings.total_ms
  std::array<LatencyStats, pipeline::kPipelineStageCount> stage_latency{};
  std::vector<MethodSummary> baselines;  ///< in EvaluatorOptions::baselines order
  double coverage = 0.0;                 ///< mean over frames
  double sparse_count = 0.0;             ///< mean over frames
  double sparse_residual_median_mm = 0.0;  ///< mean over frames of SparseResidual::median_abs_mm
  double sparse_residual_p90_mm = 0.0;     ///< mean over frames of SparseResidual::p90_abs_mm
  double peak_host_memory_mb = 0.0;        ///< the process's peak RSS at the end of the run
  double peak_device_memory_mb = -1.0;     ///< CUDA tensors' peak during the run; < 0 = not measured
  std::optional<SelfCheckSummary> self_check;  ///< when the pipeline's self-check is enabled
  std::vector<FrameRecord> records;        ///< per frame: the model, then the baselines
  std::vector<std::string> panel_files;    ///< written panels
  std::vector<std::string> plot_files;     ///< metrics_over_time.png, error_strip.png (sequence_plots.h)
  std::string frames_csv;                  ///< path written, empty if none
  std::string summary_json;                ///< path written, empty if none
};

/// One point count of a sweep.
struct SweepPoint {
  int64_t points = 0;
  EvalSummary summary;
};

/// Writes summary.json: the top level describes `main` (source, model, device, precision, points,
/// seed, frames, skipped (count), skipped_frames [{index, id, reason}], rmse_mm, mae_mm, rel,
/// delta1, metrics {all 11 keys}, coverage, latency_ms {median, p90, p99, mean, max, count},
/// stage_latency_median_ms {<stage>: ms}, sparse_count, sparse_residual_mm {median, p90},
/// peak_host_memory_mb, peak_device_memory_mb (null if not measured), self_check ({checked_frames,
/// model_worse_frames, truly_worse_frames, verdict_agreement, mae_rank_correlation, fallback_frames}
/// or null when the pipeline ran none), baselines {<name>: {rmse_mm,
/// mae_mm, rel, delta1, metrics, latency_ms}}, panels [file names], plots [file names]); with a sweep, "sweep":
/// {"<N>": the same block for each point count}. Throws EvalError if the file cannot be written.
void write_summary_json(const std::string& path, const EvalSummary& main, const std::vector<SweepPoint>& sweep = {});
/// Writes frames.csv of `summary.records`. Throws EvalError if the file cannot be written.
void write_frames_csv(const std::string& path, const EvalSummary& summary);

class Evaluator {
 public:
  /// Keeps a reference to `pipeline`. Throws EvalError for invalid options.
  Evaluator(pipeline::CompletionPipeline& pipeline, EvaluatorOptions options);

  /// Evaluates every frame of `source` and writes the files of out_dir. A frame the pipeline
  /// rejects (pipeline::InputError), or whose GT has no valid pixel the network sees, is skipped
  /// with its reason. Every method is judged on the same pixels: valid GT the network sees; where
  /// the completion is invalid (outside its depth range) it counts as 0 mm, i.e. as an error.
  /// Throws EvalError when no frame was evaluated (naming the source and the first skip reason);
  /// exceptions of the source and of the files propagate.
  EvalSummary run(FrameSource& source);

  const EvaluatorOptions& options() const { return options_; }

 private:
  pipeline::CompletionPipeline& pipeline_;
  EvaluatorOptions options_;
};

/// Makes a fresh source positioned at the first frame (each run of a sweep reads the frames anew).
using FrameSourceFactory = std::function<std::unique_ptr<FrameSource>()>;

struct SweepResult {
  EvalSummary main;               ///< the run at options.points (writes frames.csv and panels)
  std::vector<SweepPoint> sweep;  ///< one per count, in the given order
};

/// Evaluates at options.points (the main run: frames.csv, panels, the top level of summary.json),
/// then once per count of `counts` with out_dir unset (a count equal to options.points reuses the
/// main run), and writes one summary.json with a "sweep.<N>" block per count. Throws EvalError for
/// an empty list, a count <= 0 or a repeated count, and as Evaluator::run for any run.
SweepResult run_sweep(pipeline::CompletionPipeline& pipeline, const EvaluatorOptions& options,
                      const FrameSourceFactory& source_factory, const std::vector<int64_t>& counts);

/// A frame id as a file-name part: characters other than [A-Za-z0-9._-] become '_', and only the
/// last 80 characters are kept (the most specific part of a path).
std::string sanitize_id(const std::string& id);
/// "NNNN_<id>.png": the panel of frame `index` (zero-padded to 4 digits), the id sanitised and
/// without an image or HDF5 file extension (.png, .jpg, .jpeg, .tif, .tiff, .h5).
std::string panel_file_name(int64_t index, const std::string& id);

}  // namespace endoddc::eval
