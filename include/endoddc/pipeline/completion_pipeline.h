// CompletionPipeline: the one path from camera frames to metric depth (DESIGN.md §4), used by the
// nodelet, the evaluators, the benchmark and the trainer's validation.
//
// A frame of any size with pinhole intrinsics goes in; dense depth in mm at the camera's own
// resolution and intrinsics comes out. In between: validation (typed InputError), the frame
// geometry (resize + crop or pad to the network size, intrinsics kept consistent, the mapping back
// remembered), ImageNet normalisation, the network on the configured device and precision, and the
// mapping of the dense depth back to the input grid. Pixels without network support (padding, or
// outside the crop) and depth outside [min_depth_mm, max_depth_mm] are marked invalid.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include <torch/torch.h>

#include "endoddc/data/intrinsics.h"
#include "endoddc/pipeline/diffusion_sampling.h"
#include "endoddc/model/endoddc.h"
#include "endoddc/pipeline/frame_geometry.h"
#include "endoddc/pipeline/graphed_inference.h"
#include "endoddc/pipeline/input_error.h"
#include "endoddc/pipeline/precision.h"
#include "endoddc/pipeline/sample_correction.h"
#include "endoddc/pipeline/fine_detail.h"
#include "endoddc/pipeline/self_check.h"
#include "endoddc/pipeline/stage_timer.h"

namespace endoddc::pipeline {

/// Channel order of an 8-bit colour image.
enum class ChannelOrder { kRgb, kBgr };

/// One camera frame. Exactly one of sparse_depth_mm and sparse_points_mm is defined. A depth image
/// must be finite and non-negative (the ROS layer turns NaN = "no return" into 0); points with a
/// non-finite coordinate, behind the camera or outside the image are not measurements and are
/// ignored, as an organised ToF cloud carries NaN for pixels without a return.
struct CompletionInput {
  torch::Tensor image;                  ///< [H,W,3] uint8 (or [H,W] uint8 grey), CPU, rows contiguous
  ChannelOrder channel_order = ChannelOrder::kRgb;
  data::Intrinsics K;                   ///< of the image's own H x W grid
  torch::Tensor sparse_depth_mm;        ///< [H,W] float32 mm registered to the image, 0 = none
  torch::Tensor sparse_points_mm;       ///< [N,3] float32 (x,y,z) mm in the camera's optical frame
};

/// How well the network's dense depth (at the input resolution, before the sample correction)
/// agrees with the sparse samples it was given.
struct SparseResidual {
  int64_t count = 0;             ///< samples where the output is valid
  double median_abs_mm = 0.0;    ///< median |dense - sparse|
  double p90_abs_mm = 0.0;       ///< 90th percentile (nearest rank)
};

struct CompletionResult {
  torch::Tensor depth_mm;  ///< [H,W] float32 CPU, mm; 0 where invalid
  torch::Tensor valid;     ///< [H,W] bool CPU: supported and within [min_depth_mm, max_depth_mm]
  torch::Tensor supported; ///< [H,W] bool CPU: pixels the network sees (all but a crop's cut-off)
  data::Intrinsics K;      ///< = the input's intrinsics (the output lies on the input grid)
  /// [H,W] float32 CPU mm: every sample of the frame on the input grid as the pipeline read it
  /// (points projected), the self-check's held-out ones included; 0 = none.
  torch::Tensor sparse_depth_mm;
  int64_t sparse_count = 0;  ///< valid sparse samples in the frame (after projection of points)
  int64_t sparse_used = 0;   ///< of them given to the network (all but the self-check's held-out ones)
  /// [H,W] bool CPU: the samples the self-check held out; undefined when none was (so the samples
  /// the network got are sparse_depth_mm where this is false).
  torch::Tensor held_out;
  /// The network's own completion ([H,W] float32 mm, 0 where invalid, and its validity): the same
  /// tensors as depth_mm and valid unless the self-check's fallback replaced them, so a report can
  /// judge the network on the frames it was replaced.
  torch::Tensor network_depth_mm;
  torch::Tensor network_valid;
  SparseResidual residual;   ///< at the samples the network was given (all but the held-out ones)
  SelfCheckResult self_check;
  PipelineTimings timings;
  bool graph_replayed = false;  ///< the network ran as a CUDA graph replay (no network stage timings)
};

struct PipelineOptions {
  /// Which network: neither set = the shipped default model (shipped_model.h); `weights` = a
  /// safetensors file with its options (endoddc_train's output); `model` = a preset or model YAML
  /// with random weights (tests, timing). Setting both is an error.
  std::string model;
  std::string weights;
  std::string device = "cpu";   ///< cpu | cuda | cuda:N
  std::string precision = "fp32";  ///< fp32 | bf16 | fp16 (autocast, see precision.h)
  /// Intra-op threads; 0 keeps libtorch's default. Process-wide (libtorch has one pool): of several
  /// pipelines in one process (nodelets in one manager) the last one built sets it for all.
  int64_t threads = 0;
  int64_t network_height = 0;   ///< 0 = the model's input_height (its training size)
  int64_t network_width = 0;    ///< 0 = the model's input_width
  FitMode fit = FitMode::kCrop;
  double min_depth_mm = 0.5;    ///< output depth below this is invalid
  double max_depth_mm = 150.0;  ///< output depth above this is invalid
  /// After the network, at the input resolution: the depth follows the samples it was given
  /// (sample_correction.h). Held-out self-check samples are never used for it.
  SampleCorrectionOptions sample_correction;
  /// After the sample correction: where the samples resolve the surface finer than the network,
  /// their linear interpolation (fine_detail.h).
  FineDetailOptions fine_detail;
  SelfCheckOptions self_check;  ///< hold out samples to check the network on every frame
  DiffusionSampling sampling;   ///< the diffusion's DDIM schedule (default: the model's own)
  /// Speed on a GPU (README "Performance"). cuda_graphs: capture the network once for the network
  /// size and replay it for every frame (graphed_inference.h); a CUDA device only, and a model whose
  /// capture fails runs eagerly (graph_status() says why).
  bool cuda_graphs = false;
  /// cuDNN times its algorithms for every new shape and keeps the fastest (process-wide; false
  /// leaves libtorch's setting alone, and so does a pipeline wrapping a model). CUDA only.
  bool cudnn_benchmark = true;
  /// Network stages run in channels-last (NHWC) memory format: any of backbone, gru, diffusion, spn
  /// (memory_format.h). Models the pipeline loads itself only.
  std::vector<std::string> channels_last;
  /// Time every stage (on a GPU with CUDA events, which never stall the queue: stage_timer.h);
  /// false: only the total and the host's pre- and post-processing by the host clock (on a GPU the
  /// post-processing then includes the wait for the network). A graph replay has no network stages.
  bool stage_timing = true;
  /// `device: cuda` on a machine without a usable CUDA device: run on the CPU (in fp32, without
  /// CUDA graphs) instead of failing; cpu_fallback() says so. Models the pipeline loads itself only.
  bool allow_cpu_fallback = false;

  /// Throws io::ConfigError naming the field for an inconsistent value.
  void validate() const;
};

/// The fields of PipelineOptions for io/options_document.h (the nodelet's and the tools' YAML).
template <typename V>
void visit(V& v, PipelineOptions& o) {
  v.field("model", o.model);
  v.field("weights", o.weights);
  v.field("device", o.device);
  v.field("precision", o.precision);
  v.field("threads", o.threads);
  v.field("network_height", o.network_height);
  v.field("network_width", o.network_width);
  v.enum_field("fit", o.fit, parse_fit_mode);
  v.field("min_depth_mm", o.min_depth_mm);
  v.field("max_depth_mm", o.max_depth_mm);
  visit_child(v, "sample_correction", o.sample_correction);
  visit_child(v, "fine_detail", o.fine_detail);
  visit_child(v, "self_check", o.self_check);
  visit_child(v, "sampling", o.sampling);
  v.field("cuda_graphs", o.cuda_graphs);
  v.field("cudnn_benchmark", o.cudnn_benchmark);
  v.field("channels_last", o.channels_last);
  v.field("stage_timing", o.stage_timing);
  v.field("allow_cpu_fallback", o.allow_cpu_fallback);
}

/// PipelineOptions from a YAML/JSON document (absent keys keep their defaults), validated.
/// Throws io::ConfigError naming the source and the key.
PipelineOptions pipeline_options_from_string(const std::string& document, const std::string& source = "<string>");
std::string pipeline_options_to_json(const PipelineOptions& options);

/// The diffusion schedule a pipeline runs, for logs and diagnostics.
struct SamplingStatus {
  std::string in_use;   ///< describe_sampling of the schedule in use
  std::string trained;  ///< the same for the schedule stored with the model
  /// Whether the two visit the same timesteps (another schedule costs accuracy: diffusion_sampling.h).
  bool is_trained = true;
  /// A request_sampling not yet applied (it takes effect at the next complete()).
  bool pending = false;
  /// The last schedule set or accepted by request_sampling, as asked for.
  DiffusionSampling sampling;
};

class CompletionPipeline {
 public:
  /// Loads the weights (or builds the model), moves it to the device. Throws io::ConfigError for a
  /// bad option (unknown device, preset or precision, a device this libtorch lacks) and
  /// io::TensorFileError / io::WeightsError for an unusable weights file.
  explicit CompletionPipeline(const PipelineOptions& options);
  /// Wraps a model built elsewhere (the trainer's validation, tests); the model is put in eval mode
  /// for each call and its previous mode restored. It runs where its owner put it: options.device
  /// is not used, and neither are channels_last (an error) and cudnn_benchmark.
  CompletionPipeline(model::EndoDdc model, const PipelineOptions& options);

  /// Completes one frame. Throws InputError for a frame it cannot use (the pipeline stays usable).
  /// Thread-compatible: one call at a time per pipeline.
  CompletionResult complete(const CompletionInput& input);

  /// Switches the diffusion schedule for later frames (resolved against the schedule stored with
  /// the model). Throws io::ConfigError, changing nothing, for one the model rejects. Not
  /// concurrent with complete().
  void set_sampling(const DiffusionSampling& sampling);
  /// The same from another thread (a ROS reconfigure callback while a worker completes frames):
  /// checked at once (io::ConfigError, nothing changed, for one the model rejects) and applied at
  /// the start of the next complete(). A later request replaces one not yet applied. Returns the
  /// status as it will be once applied.
  SamplingStatus request_sampling(const DiffusionSampling& sampling);
  /// The schedule in use and the trained one. Thread-safe.
  SamplingStatus sampling_status() const;
  /// Why the pipeline runs on the CPU although options.device named a CUDA device
  /// (allow_cpu_fallback), or "" when it runs where it was asked to.
  const std::string& cpu_fallback() const { return cpu_fallback_; }

  const PipelineOptions& options() const { return options_; }
  const model::ModelOptions& model_options() const { return model_->options(); }
  /// The diffusion options stored with the model, before `sampling` was applied.
  const diffusion::DiffusionOptions& stored_diffusion() const { return stored_diffusion_; }
  int64_t network_height() const { return network_height_; }
  int64_t network_width() const { return network_width_; }
  Precision precision() const { return precision_; }
  model::EndoDdc& model() { return model_; }
  torch::Device device() const { return device_; }
  /// e.g. "small (13.6 M parameters)" or the weights file name.
  const std::string& model_name() const { return model_name_; }
  /// CUDA graphs: "off", "not captured yet", "replaying a graph for 1x3x256x320", or why the network
  /// runs eagerly instead ("eager: ..."), for logs and diagnostics.
  std::string graph_status() const;

 private:
  PipelineOptions options_;
  model::EndoDdc model_{nullptr};
  torch::Device device_{torch::kCPU};
  Precision precision_ = Precision::kFp32;
  int64_t network_height_ = 0, network_width_ = 0;
  std::string model_name_;
  diffusion::DiffusionOptions stored_diffusion_;  // the model's own schedule, before `sampling`
  std::unique_ptr<GraphedInference> graph_;     // the captured network, when cuda_graphs is on
  std::string graph_failure_;                   // why capture failed (eager from then on)
  std::string cpu_fallback_;
  // A schedule asked for by request_sampling and the status, shared with other threads.
  mutable std::mutex sampling_mutex_;
  std::optional<DiffusionSampling> requested_sampling_;
  SamplingStatus sampling_status_;

  model::ModelOptions trained_options_;  // the model's options with its stored schedule; fixed

  void apply_requested_sampling();
  SamplingStatus status_for(const DiffusionSampling& sampling) const;
  void configure();
  // The network on the device inputs: a graph replay when one is (or can be) captured, else eager.
  torch::Tensor run_network(const torch::Tensor& rgb, const torch::Tensor& sparse_mm, DeviceStageTimer& timer,
                            bool& replayed);
};

}  // namespace endoddc::pipeline
