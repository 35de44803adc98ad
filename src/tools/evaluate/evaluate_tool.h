// endoddc_evaluate: the 11 metrics, latency and memory of a CompletionPipeline on the test frames
// of a dataset folder, beside the classical baselines, with an optional sparsity sweep
// (eval/evaluator.h). The logic of the tool, kept out of its main so tests can run it.
#pragma once

#include <cstdint>
#include <optional>
#include <ostream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "endoddc/data/sensor_range.h"
#include "endoddc/eval/evaluator.h"
#include "endoddc/pipeline/completion_pipeline.h"

namespace endoddc::tools {

/// Everything the command line sets.
struct EvaluateConfig {
  std::string data_dir;        ///< --data
  std::string format;          ///< --format: c3vd | h5 | stereomis
  std::string out_dir;         ///< --out
  /// The pipeline as the flags of add_pipeline_flags set it (--weights, --model, --device,
  /// --precision, --threads, --network-height/width, --no-sample-correction, --correction-spacing,
  /// --self-check, --fallback, the sampling flags); default_pipeline() where none is given.
  pipeline::PipelineOptions pipeline = default_pipeline();
  int64_t points = 500;        ///< --points: per frame from the GT; 0 = the dataset's own sparse input
  std::vector<int64_t> sweep;  ///< --sweep 50,500,5000,50000; empty = no sweep
  /// --pattern and its shape flags (--grid-fov, --grid-jitter, --spot-radius, --spot-fov,
  /// --stereo-min-texture): the sensor that measures --points pixels (data/sensor_range.h).
  std::string pattern = "uniform";
  data::SparseSamplerOptions sensor;
  double noise_sigma_mm = 0.0;     ///< --noise-sigma: Gaussian depth noise sigma_mm + relative * depth
  double noise_relative = 0.0;     ///< --noise-relative
  double outlier_fraction = 0.0;   ///< --outliers: share of samples replaced by outliers
  int64_t frames = 0;          ///< --frames: at most this many; 0 = all
  uint64_t seed = 43;          ///< --seed of the sparse sampling
  int64_t panels = 4;          ///< --panels: PNG panels of the first N frames
  std::vector<std::string> baselines{"nearest", "ip_basic"};  ///< --baselines (or "none")
  bool quiet = false;          ///< --quiet: no progress on stderr

  /// The evaluators' pipeline defaults: PipelineOptions' own, with two intra-op threads
  /// (libtorch's default pool slows small networks on shared cores, DESIGN.md §1).
  static pipeline::PipelineOptions default_pipeline();
};

/// The flags every evaluation tool shares (all but where the frames come from): --out, the
/// pipeline's (common/pipeline_flags.h, with --correction-spacing, --self-check and --fallback),
/// --points, --sweep, --pattern with its shape and noise flags, --frames, --seed, --panels,
/// --baselines, --quiet.
void add_evaluation_flags(CLI::App& app, EvaluateConfig& config);
/// app.parse with the tools' conventions: --help on `out` (exit 0), a bad command line as one line
/// "<program>: error: ..." on `err`. Returns false when parsing decided the exit status.
bool parse_command_line(CLI::App& app, const std::string& program, int argc, const char* const* argv,
                        std::ostream& out, std::ostream& err, int& exit_code);

/// Parses the command line. Returns nullopt when parsing already decided the exit status, which is
/// then stored in `exit_code`: --help (printed on `out`, 0) or a bad command line (one line on
/// `err`, non-zero).
std::optional<EvaluateConfig> parse_evaluate_args(int argc, const char* const* argv, std::ostream& out,
                                                  std::ostream& err, int& exit_code);

/// Throws io::ConfigError naming the flag for a value that cannot work (negative counts, a sweep
/// count <= 0 or repeated, only one of the network sizes, ...).
void validate(const EvaluateConfig& config);
eval::EvaluatorOptions to_evaluator_options(const EvaluateConfig& config);

/// The human summary: model vs baselines (RMSE, MAE, REL, δ1, latency median / p90), frames, the
/// sweep's RMSE per count, and the path of summary.json.
std::string format_summary(const eval::EvalSummary& main, const std::vector<eval::SweepPoint>& sweep);

/// Opens the data (first, so a bad folder or format fails before the model loads), builds the
/// pipeline, evaluates (with the sweep if asked), prints format_summary on `out` and progress and
/// skipped frames on `err`. Throws what the pieces throw (eval::EvalError when no frame was
/// evaluated, data::DataError, io::ConfigError, ...).
eval::SweepResult run_evaluate(const EvaluateConfig& config, std::ostream& out, std::ostream& err);

/// run_evaluate's body for any frame source (the bag evaluator's too): the source opens first, then
/// the pipeline loads, the frames (and the sweep) are evaluated, and the summary is printed.
eval::SweepResult run_evaluation(const EvaluateConfig& config, const eval::FrameSourceFactory& factory,
                                 const std::string& program, std::ostream& out, std::ostream& err);

/// The whole tool: parse, then run_evaluate under run_tool. Returns the exit status.
int evaluate_main(int argc, const char* const* argv, std::ostream& out, std::ostream& err);

}  // namespace endoddc::tools
