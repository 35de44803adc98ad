#include "endoddc/pipeline/completion_pipeline.h"

#include <chrono>
#include <cmath>
#include <filesystem>
#include <sstream>

#include <ATen/CPUGeneratorImpl.h>

#include "endoddc/common/depth_constants.h"
#include "endoddc/data/baselines.h"
#include "endoddc/data/depth_sample.h"
#include "endoddc/io/config_error.h"
#include "endoddc/io/options_document.h"
#include "endoddc/model/input_rules.h"
#include "endoddc/model/model_options_io.h"
#include "endoddc/model/model_weights.h"
#include "endoddc/pipeline/device.h"
#include "endoddc/pipeline/memory_format.h"
#include "endoddc/pipeline/projection.h"
#include "endoddc/pipeline/shipped_model.h"

namespace endoddc::pipeline {
namespace {

// A preset's random weights drawn from the model's own seed (ModelOptions::seed), so two runs of
// one preset give the same numbers; the process's generator is left where it was.
model::EndoDdc model_with_seeded_weights(const model::ModelOptions& options) {
  auto generator = at::detail::getDefaultCPUGenerator();
  const auto saved = generator.get_state();
  torch::manual_seed(options.seed);
  model::EndoDdc model(options);
  generator.set_state(saved);
  return model;
}

// Module::to(device, dtype) would also cast the integer buffers (BatchNorm's
// num_batches_tracked) to float: only floating-point tensors are cast here.
void to_device_in_float32(torch::nn::Module& module, const torch::Device& device) {
  module.to(device);
  torch::NoGradGuard no_grad;
  for (auto& t : module.parameters()) {
    if (t.is_floating_point() && t.scalar_type() != torch::kFloat) t.set_data(t.to(torch::kFloat));
  }
  for (auto& t : module.buffers()) {
    if (t.is_floating_point() && t.scalar_type() != torch::kFloat) t.set_data(t.to(torch::kFloat));
  }
}

std::string shape_text(const torch::Tensor& t) {
  std::ostringstream out;
  out << t.sizes();
  return out.str();
}

// Restores a module's training flag on scope exit.
class EvalModeScope {
 public:
  explicit EvalModeScope(model::EndoDdc& model) : model_(model), was_training_(model->is_training()) {
    if (was_training_) model_->eval();
  }
  ~EvalModeScope() {
    if (was_training_) model_->train();
  }

 private:
  model::EndoDdc& model_;
  bool was_training_;
};

void check_intrinsics(const data::Intrinsics& K) {
  const bool finite = std::isfinite(K.fx) && std::isfinite(K.fy) && std::isfinite(K.cx) && std::isfinite(K.cy);
  if (!finite || K.fx <= 0.0 || K.fy <= 0.0) {
    std::ostringstream out;
    out << "intrinsics must have positive finite focal lengths and a finite principal point, got fx=" << K.fx
        << " fy=" << K.fy << " cx=" << K.cx << " cy=" << K.cy;
    throw InputError(out.str());
  }
}

// [H,W,3] or [H,W] uint8 -> [3,H,W] float32 RGB in [0,1].
torch::Tensor image_to_rgb(const torch::Tensor& image, ChannelOrder order) {
  if (!image.defined()) throw InputError("no image");
  if (image.scalar_type() != torch::kUInt8) {
    throw InputError(std::string("image must be 8-bit (uint8), got ") + c10::toString(image.scalar_type()));
  }
  if (!image.device().is_cpu()) throw InputError("image must be in host memory");
  const bool grey = image.dim() == 2;
  if (!grey && !(image.dim() == 3 && image.size(2) == 3)) {
    throw InputError("image must be [H,W,3] (colour) or [H,W] (grey), got " + shape_text(image));
  }
  if (image.size(0) < 1 || image.size(1) < 1) throw InputError("image is empty: " + shape_text(image));
  if (grey) return image.to(torch::kFloat).div(255.0).unsqueeze(0).expand({3, -1, -1}).contiguous();
  auto rgb = image.permute({2, 0, 1}).to(torch::kFloat).div(255.0);  // [3,H,W]
  if (order == ChannelOrder::kBgr) rgb = rgb.flip({0});
  return rgb.contiguous();
}

// The sparse input as a [1,H,W] float32 depth image on the image grid.
torch::Tensor sparse_to_image(const CompletionInput& input, int64_t height, int64_t width) {
  const bool has_image = input.sparse_depth_mm.defined(), has_points = input.sparse_points_mm.defined();
  if (has_image == has_points) throw InputError("give sparse depth either as an image or as points (exactly one)");
  if (has_points) {
    const auto& points = input.sparse_points_mm;
    if (points.dim() != 2 || points.size(1) != 3 || !points.is_floating_point()) {
      throw InputError("sparse points must be [N,3] floating point (x,y,z mm), got " + shape_text(points));
    }
    return project_points(points.to(torch::kFloat), input.K, height, width).unsqueeze(0);
  }
  const auto& depth = input.sparse_depth_mm;
  if (!depth.is_floating_point()) {
    throw InputError(std::string("sparse depth must be floating point mm, got ") + c10::toString(depth.scalar_type()));
  }
  const auto depth_hw = depth.dim() == 3 && depth.size(0) == 1 ? depth[0] : depth;
  if (depth_hw.dim() != 2 || depth_hw.size(0) != height || depth_hw.size(1) != width) {
    throw InputError("sparse depth " + shape_text(depth) + " does not match the image size " + std::to_string(height) +
                     "x" + std::to_string(width));
  }
  const auto depth_mm = depth_hw.to(torch::kFloat).unsqueeze(0);  // [1,H,W]
  if (!torch::isfinite(depth_mm).all().item<bool>()) {
    throw InputError("sparse depth has non-finite values (use 0 for pixels without a measurement)");
  }
  if ((depth_mm < 0).any().item<bool>()) throw InputError("sparse depth has negative values");
  return depth_mm.contiguous();
}

// Nearest-rank percentile of a 1-D float tensor (not empty).
double nearest_rank(const torch::Tensor& sorted, double q) {
  const int64_t n = sorted.size(0);
  const auto rank = static_cast<int64_t>(std::ceil(q * static_cast<double>(n))) - 1;
  return sorted[std::clamp<int64_t>(rank, 0, n - 1)].item<double>();
}

// The network's depth and nearest fill from the kept samples, both against the held-out samples
// the network sees. Its raw depth is judged, not the range-checked output: a network that puts
// depth out of range (or NaN, taken as 0) there is wrong there, not excused.
SelfCheckResult run_self_check(const SelfCheckSplit& split, const torch::Tensor& sparse_mm,
                               const torch::Tensor& network_depth_mm, const torch::Tensor& supported,
                               int64_t min_held_out) {
  SelfCheckResult r;
  const auto judged = split.held & supported;
  r.held_out = judged.sum().item<int64_t>();
  if (r.held_out < min_held_out) return r;
  r.checked = true;
  const auto truth = sparse_mm.masked_select(judged);
  const auto model_error = torch::nan_to_num(network_depth_mm, 0.0, 0.0, 0.0).masked_select(judged) - truth;
  const auto nearest_error = data::nearest_fill(split.kept_mm).masked_select(judged) - truth;
  r.model_mae_mm = model_error.abs().mean().item<double>();
  r.model_rmse_mm = model_error.square().mean().sqrt().item<double>();
  r.nearest_mae_mm = nearest_error.abs().mean().item<double>();
  r.nearest_rmse_mm = nearest_error.square().mean().sqrt().item<double>();
  r.model_worse = r.model_mae_mm > r.nearest_mae_mm;
  return r;
}

}  // namespace

void PipelineOptions::validate() const {
  auto fail = [](const std::string& what) { throw io::ConfigError("pipeline option " + what); };
  if (threads < 0) fail("'threads' must be >= 0");
  if (!model.empty() && !weights.empty()) {
    fail("'model' (random weights of a preset) and 'weights' (a trained file) exclude each other; set one");
  }
  for (const auto& [name, side] : {std::pair<const char*, int64_t>{"network_height", network_height},
                                   std::pair<const char*, int64_t>{"network_width", network_width}}) {
    if (side == 0) continue;
    if (side < model::kMinInputSide || side % model::kInputMultiple != 0) {
      fail(std::string("'") + name + "' must be 0 (the model's size) or a multiple of " +
           std::to_string(model::kInputMultiple) + " of at least " + std::to_string(model::kMinInputSide) + ", got " +
           std::to_string(side));
    }
  }
  if (!(min_depth_mm >= 0.0 && min_depth_mm < max_depth_mm)) {
    fail("'min_depth_mm' and 'max_depth_mm' must satisfy 0 <= min < max");
  }
  fine_detail.validate();
  parse_precision(precision);
  try {
    check_channels_last_stages(channels_last);
  } catch (const io::ConfigError& e) {
    fail(std::string("'channels_last': ") + e.what());
  }
  sample_correction.validate();
  self_check.validate();
  sampling.validate();
}

PipelineOptions pipeline_options_from_string(const std::string& document, const std::string& source) {
  PipelineOptions options;
  io::read_options(io::parse_options_document(document, source), source, "pipeline option", options);
  try {
    options.validate();
  } catch (const io::ConfigError& e) {
    throw io::ConfigError(source + ": " + e.what());
  }
  return options;
}

std::string pipeline_options_to_json(const PipelineOptions& options) { return io::write_options(options).dump(); }

CompletionPipeline::CompletionPipeline(const PipelineOptions& options) : options_(options) {
  options_.validate();
  if (options_.allow_cpu_fallback && options_.device.rfind("cuda", 0) == 0 && !torch::cuda::is_available()) {
    cpu_fallback_ = "device '" + options_.device + "' is not available (this libtorch sees no CUDA device)";
    options_.device = "cpu";
    // Reduced precision is a GPU speed option; the CPU runs what the model was trained in.
    options_.precision = "fp32";
    options_.cuda_graphs = false;
  }
  try {
    device_ = parse_device(options_.device);
  } catch (const io::ConfigError& e) {
    if (options_.device.rfind("cuda", 0) != 0) throw;
    throw io::ConfigError(std::string(e.what()) + " (allow_cpu_fallback runs on the CPU instead)");
  }
  precision_ = parse_precision(options_.precision);
  check_precision_supported(precision_, device_);
  if (options_.weights.empty() && options_.model.empty()) {
    model_ = load_shipped_model().model;
    model_name_ = kShippedModelName;
  } else if (options_.weights.empty()) {
    model_ = model_with_seeded_weights(model::resolve_model_options(options_.model));
    model_name_ = options_.model + " (random weights)";
  } else {
    if (!std::filesystem::exists(options_.weights)) {
      throw io::ConfigError("weights file '" + options_.weights + "' does not exist");
    }
    model_ = model::load_model(options_.weights).model;
    model_name_ = std::filesystem::path(options_.weights).filename().string();
  }
  model_->eval();
  apply_channels_last(model_, options_.channels_last);
  // Process-wide, so only a pipeline that owns its model turns it on: a wrapped model's owner (the
  // trainer) keeps libtorch's setting and its reproducibility.
  if (device_.is_cuda() && options_.cudnn_benchmark) at::globalContext().setBenchmarkCuDNN(true);
  configure();
}

CompletionPipeline::CompletionPipeline(model::EndoDdc model, const PipelineOptions& options)
    : options_(options), model_(std::move(model)) {
  TORCH_CHECK(model_, "CompletionPipeline: undefined model");
  options_.validate();
  precision_ = parse_precision(options_.precision);
  // A wrapped model stays where its owner put it (the trainer's device).
  device_ = model_->parameters().front().device();
  check_precision_supported(precision_, device_);
  if (!options_.channels_last.empty()) {
    throw io::ConfigError("pipeline option 'channels_last' applies to a model the pipeline loads itself, not to a "
                          "wrapped one (its owner chose its memory format)");
  }
  model_name_ = model_->options().preset;
  configure();
}

void CompletionPipeline::set_sampling(const DiffusionSampling& sampling) {
  apply_sampling(model_, stored_diffusion_, sampling);
  options_.sampling = sampling;
  // A graph holds the kernels of the old schedule: capture again at the next frame.
  graph_.reset();
  graph_failure_.clear();
  auto status = status_for(sampling);
  std::lock_guard<std::mutex> lock(sampling_mutex_);
  status.pending = requested_sampling_.has_value();
  if (status.pending) status.sampling = sampling_status_.sampling;
  sampling_status_ = status;
}

SamplingStatus CompletionPipeline::request_sampling(const DiffusionSampling& sampling) {
  // Reads only what construction fixed (the stored schedule), never the model the worker runs.
  check_sampling(stored_diffusion_, sampling);
  auto status = status_for(sampling);
  status.pending = true;
  std::lock_guard<std::mutex> lock(sampling_mutex_);
  requested_sampling_ = sampling;
  sampling_status_.pending = true;
  sampling_status_.sampling = sampling;
  return status;
}

SamplingStatus CompletionPipeline::sampling_status() const {
  std::lock_guard<std::mutex> lock(sampling_mutex_);
  return sampling_status_;
}

SamplingStatus CompletionPipeline::status_for(const DiffusionSampling& sampling) const {
  auto in_use = trained_options_;
  in_use.diffusion = resolve_sampling(stored_diffusion_, sampling);
  SamplingStatus status;
  status.in_use = describe_sampling(in_use);
  status.trained = describe_sampling(trained_options_);
  status.is_trained = !in_use.use_diffusion || same_schedule(in_use.diffusion, stored_diffusion_);
  status.sampling = sampling;
  return status;
}

void CompletionPipeline::apply_requested_sampling() {
  std::optional<DiffusionSampling> requested;
  {
    std::lock_guard<std::mutex> lock(sampling_mutex_);
    requested.swap(requested_sampling_);
  }
  if (requested) set_sampling(*requested);
}

std::string CompletionPipeline::graph_status() const {
  if (!options_.cuda_graphs) return "off";
  if (graph_) return "replaying a graph for " + graph_->size_text();
  if (!graph_failure_.empty()) return "eager: " + graph_failure_;
  return "not captured yet (at the first frame)";
}

void CompletionPipeline::configure() {
  if (options_.cuda_graphs) {
    // Refused here rather than at the first frame: a configuration error, not a frame's.
    const auto obstacle = graph_capture_obstacle(model_, device_);
    if (!obstacle.empty()) throw io::ConfigError("pipeline option 'cuda_graphs': " + obstacle);
  }
  stored_diffusion_ = model_->options().diffusion;
  trained_options_ = model_->options();
  set_sampling(options_.sampling);
  if (options_.threads > 0) torch::set_num_threads(static_cast<int>(options_.threads));
  // Weights stay float32: reduced precision is autocast's business (precision.h).
  to_device_in_float32(*model_, device_);
  network_height_ = options_.network_height > 0 ? options_.network_height : model_->options().input_height;
  network_width_ = options_.network_width > 0 ? options_.network_width : model_->options().input_width;
  int64_t parameters = 0;
  for (const auto& p : model_->parameters()) parameters += p.numel();
  std::ostringstream name;
  name.precision(3);
  name << model_name_ << ", " << parameters / 1e6 << " M parameters";
  model_name_ = name.str();
}

torch::Tensor CompletionPipeline::run_network(const torch::Tensor& rgb, const torch::Tensor& sparse_mm,
                                              DeviceStageTimer& timer, bool& replayed) {
  EvalModeScope eval_mode(model_);
  const int64_t batch = rgb.size(0), height = rgb.size(2), width = rgb.size(3);
  if (options_.cuda_graphs && !graph_ && graph_failure_.empty()) {
    try {
      graph_ = std::make_unique<GraphedInference>(model_, device_, precision_, batch, height, width);
    } catch (const GraphCaptureError& e) {
      graph_failure_ = e.what();  // eager from now on; graph_status() tells the caller
    }
  }
  if (graph_ && graph_->matches(batch, height, width)) {
    replayed = true;
    return graph_->run(rgb, sparse_mm);
  }
  const AutocastScope autocast(precision_, device_);
  model::ForwardOptions forward;
  if (options_.stage_timing) forward.observer = &timer;
  return model_->infer(rgb, sparse_mm, forward).depth_mm;
}

CompletionResult CompletionPipeline::complete(const CompletionInput& input) {
  apply_requested_sampling();  // checked when it was asked for
  const auto started = std::chrono::steady_clock::now();
  DeviceStageTimer timer(device_, options_.stage_timing);
  CompletionResult result;
  result.K = input.K;

  timer.begin(PipelineStage::kPreprocess);
  check_intrinsics(input.K);
  const auto rgb = image_to_rgb(input.image, input.channel_order);  // [3,H,W] in [0,1]
  const int64_t height = rgb.size(1), width = rgb.size(2);
  const auto sparse_mm = sparse_to_image(input, height, width);  // [1,H,W]
  result.sparse_depth_mm = sparse_mm[0].to(torch::kCPU, torch::kFloat32).contiguous();
  result.sparse_count = (sparse_mm > kValidDepthThresholdMm).sum().item<int64_t>();
  if (result.sparse_count == 0) throw InputError("no sparse depth sample in the frame");
  // The samples the network gets: all, or all but the self-check's held-out ones.
  const auto& check = options_.self_check;
  const auto split = split_for_self_check(sparse_mm, check);
  const auto given_mm = split.held_count > 0 ? split.kept_mm : sparse_mm;
  if (split.held_count > 0) result.held_out = split.held[0];
  const auto given_valid = given_mm > kValidDepthThresholdMm;  // [1,H,W]
  result.sparse_used = result.sparse_count - split.held_count;

  const FrameGeometry geometry(height, width, network_height_, network_width_, options_.fit);
  const auto network_sparse_mm = geometry.sparse_to_network(given_mm);  // [1,h,w]
  if (!(network_sparse_mm > kValidDepthThresholdMm).any().item<bool>()) {
    throw InputError("no sparse depth sample lies inside the network's view of the frame");
  }
  const auto network_rgb = data::imagenet_normalize(geometry.rgb_to_network(rgb));  // [3,h,w]
  const bool cuda = device_.is_cuda();
  // Pinned staging lets the copies overlap with queued work on a GPU.
  auto to_device = [&](const torch::Tensor& t) {
    return cuda ? t.unsqueeze(0).pin_memory().to(device_, /*non_blocking=*/true) : t.unsqueeze(0);
  };
  const auto rgb_in = to_device(network_rgb);               // [1,3,h,w]
  const auto sparse_in = to_device(network_sparse_mm);      // [1,1,h,w]
  timer.end(PipelineStage::kPreprocess);

  torch::Tensor network_depth_mm = run_network(rgb_in, sparse_in, timer, result.graph_replayed)[0];  // [1,h,w]

  timer.begin(PipelineStage::kPostprocess);
  network_depth_mm = network_depth_mm.to(torch::kCPU, torch::kFloat);
  const auto restored = geometry.depth_to_input(network_depth_mm);  // [1,H,W]
  // A network pixel spans 1 / scale input pixels.
  const double network_pixel_px = 1.0 / std::min(geometry.scale_x(), geometry.scale_y());
  auto depth_mm = restored.depth_mm;  // [1,H,W]
  // One triangulation of the measured valid pixels for both steps (it is most of their cost at
  // tens of thousands of points).
  const bool triangles = options_.fine_detail.enabled ||
                         (options_.sample_correction.enabled &&
                          options_.sample_correction.interpolation == ResidualInterpolation::kLinear);
  const auto triangulation =
      triangles ? std::make_optional<data::SampleTriangulation>(given_valid & restored.valid) : std::nullopt;
  if (options_.sample_correction.enabled) {
    depth_mm = correct_with_samples(depth_mm, restored.valid, given_mm, options_.sample_correction, network_pixel_px,
                                    triangulation ? &*triangulation : nullptr)
                   .depth_mm;
  }
  // Every sample, the correction's outliers too: at tens of thousands of points it flags samples on
  // both sides of depth edges, which the interpolation needs (an outlier's effect stays inside its
  // own triangles, a few pixels where samples are dense).
  if (options_.fine_detail.enabled) {
    depth_mm = add_fine_detail(depth_mm, restored.valid, given_mm, *triangulation, network_pixel_px, options_.fine_detail);
  }
  const auto in_range =
      torch::isfinite(depth_mm) & (depth_mm >= options_.min_depth_mm) & (depth_mm <= options_.max_depth_mm);
  auto valid = restored.valid & in_range;  // [1,H,W]
  auto masked = [](const torch::Tensor& depth, const torch::Tensor& mask) {
    return torch::where(mask, depth, torch::zeros_like(depth))[0].contiguous();
  };
  result.network_depth_mm = masked(depth_mm, valid);
  result.network_valid = valid[0].contiguous();
  if (split.held_count > 0) {
    result.self_check = run_self_check(split, sparse_mm, depth_mm, restored.valid, check.min_held_out);
    if (result.self_check.model_worse && check.fallback == Fallback::kNearest) {
      depth_mm = data::nearest_fill(sparse_mm);
      valid = (depth_mm >= options_.min_depth_mm) & (depth_mm <= options_.max_depth_mm);
      result.self_check.fallback_used = true;
    }
  }
  result.depth_mm = result.self_check.fallback_used ? masked(depth_mm, valid) : result.network_depth_mm;
  result.valid = result.self_check.fallback_used ? valid[0].contiguous() : result.network_valid;
  result.supported = restored.valid[0].contiguous();

  // The network's own agreement with its samples (the correction would hide it): a health figure.
  const auto checked = given_valid & valid;
  result.residual.count = checked.sum().item<int64_t>();
  if (result.residual.count > 0) {
    const auto errors = (restored.depth_mm.masked_select(checked) - given_mm.masked_select(checked)).abs();
    const auto sorted = std::get<0>(errors.sort());
    result.residual.median_abs_mm = nearest_rank(sorted, 0.5);
    result.residual.p90_abs_mm = nearest_rank(sorted, 0.9);
  }
  timer.end(PipelineStage::kPostprocess);

  result.timings.stage_ms = timer.milliseconds();
  result.timings.total_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - started).count();
  return result;
}

}  // namespace endoddc::pipeline
