// The flags of the tools that run a CompletionPipeline (evaluate, evaluate_bag, bench): one
// spelling and one meaning everywhere, each written straight into pipeline::PipelineOptions
// (pipeline/completion_pipeline.h), so a tool's configuration holds the pipeline's options as they
// are instead of a copy of them field by field.
#pragma once

#include <string>

#include <CLI/CLI.hpp>

#include "endoddc/pipeline/completion_pipeline.h"
#include "endoddc/pipeline/diffusion_sampling.h"

namespace endoddc::tools {

/// The diffusion schedule (pipeline/diffusion_sampling.h): --sampling, --sampling-steps,
/// --timestep-spacing, --start-step.
inline void add_sampling_flags(CLI::App& app, pipeline::DiffusionSampling& sampling) {
  app.add_option("--sampling", sampling.preset,
                 "diffusion schedule: model (stored with the weights; the others cost accuracy) or reference (20 leading steps)");
  app.add_option("--sampling-steps", sampling.steps, "DDIM steps (overrides the --sampling preset's)");
  app.add_option("--timestep-spacing", sampling.spacing, "leading | trailing (overrides the preset's)");
  app.add_option("--start-step", sampling.start_step,
                 "diffuse the coarse depth to this timestep and sample from there (0 = the whole schedule)");
}

/// The flag groups a tool may offer beside the ones every pipeline tool has.
struct PipelineFlagGroups {
  bool correction_spacing = false;  ///< --correction-spacing
  bool self_check = false;          ///< --self-check, --fallback
  bool gpu_speed = false;           ///< --cuda-graphs, --channels-last, --no-stage-timing
};

/// Every pipeline tool: --weights and --model (alias --preset; they exclude each other), --device,
/// --precision (alias --dtype), --threads, --network-height, --network-width,
/// --no-sample-correction and the sampling flags; then the groups asked for. A flag not given
/// keeps the value `options` holds (the tool's default). Values are checked by the tools'
/// validation and PipelineOptions::validate, except --precision and --fallback, which CLI11 checks.
inline void add_pipeline_flags(CLI::App& app, pipeline::PipelineOptions& options, const PipelineFlagGroups& groups) {
  auto* weights = app.add_option("--weights", options.weights, "safetensors weights (with their model options)");
  auto* model = app.add_option("--model,--preset", options.model,
                               "model preset (paper, small, tiny) or YAML, randomly initialised; with neither "
                               "--weights nor --model the shipped model runs");
  weights->excludes(model);
  app.add_option("--device", options.device, "cpu | cuda | cuda:N");
  app.add_option("--precision,--dtype", options.precision, "fp32 | bf16 | fp16 (autocast mixed precision)")
      ->check(CLI::IsMember({"fp32", "bf16", "fp16"}));
  app.add_option("--threads", options.threads, "intra-op threads (0 = libtorch's default)");
  app.add_option("--network-height", options.network_height, "network input height (0 = the model's input size)");
  app.add_option("--network-width", options.network_width, "network input width (0 = the model's input size)");
  app.add_flag("--no-sample-correction{false}", options.sample_correction.enabled,
               "turn off the pipeline's correction of the depth with the samples at the input resolution");
  if (groups.correction_spacing) {
    app.add_option("--correction-spacing", options.sample_correction.spacing_factor,
                   "sample correction: finest scale in mean sample spacings (pipeline option "
                   "sample_correction.spacing_factor)");
    app.add_flag("--no-fine-detail{false}", options.fine_detail.enabled,
                 "turn off the blend toward the samples' linear interpolation where they are dense (pipeline option "
                 "fine_detail.enabled)");
    app.add_option("--fine-detail-scale", options.fine_detail.scale,
                   "fine detail: the triangle size at which the samples' interpolation and the network weigh the same, in network "
                   "pixels (pipeline option fine_detail.scale)");
    app.add_option("--fine-detail-beyond-hull", options.fine_detail.beyond_hull,
                   "fine detail: true | false, blend past the samples' convex hull too, toward the nearest sample "
                   "(pipeline option fine_detail.beyond_hull)");
    app.add_option("--fine-detail-beyond-hull-scale", options.fine_detail.beyond_hull_scale,
                   "fine detail: the crossover past the samples' convex hull, in network pixels (pipeline option "
                   "fine_detail.beyond_hull_scale)");
    auto& interpolation = options.sample_correction.interpolation;
    app.add_option_function<std::string>(
           "--correction-interpolation",
           [&interpolation](const std::string& name) { interpolation = pipeline::parse_residual_interpolation(name); },
           "sample correction: gaussian | linear, how the residuals at the samples spread between them (pipeline "
           "option sample_correction.interpolation)")
        ->check(CLI::IsMember({"gaussian", "linear"}));
    app.add_option("--correction-min-sigma", options.sample_correction.min_sigma_px,
                   "sample correction: the finest scale's least sigma in pixels (pipeline option "
                   "sample_correction.min_sigma_px)");
  }
  if (groups.self_check) {
    app.add_flag("--self-check", options.self_check.enabled,
                 "the pipeline's online self-check: hold out a tenth of the sparse points and compare the model with "
                 "nearest fill there; the report says how well that tracks the true error");
    auto& fallback = options.self_check.fallback;
    app.add_option_function<std::string>(
           "--fallback", [&fallback](const std::string& name) { fallback = pipeline::parse_fallback(name); },
           "none | nearest: publish nearest fill when the self-check finds the model worse")
        ->check(CLI::IsMember({"none", "nearest"}));
  }
  add_sampling_flags(app, options.sampling);
  if (groups.gpu_speed) {
    app.add_flag("--cuda-graphs", options.cuda_graphs, "replay the network as a CUDA graph (CUDA only)");
    app.add_option("--channels-last", options.channels_last,
                   "network stages in channels-last memory format, comma-separated: backbone,gru,diffusion,spn")
        ->delimiter(',');
    app.add_flag("--no-stage-timing{false}", options.stage_timing,
                 "time only the whole frame and the host stages (no CUDA event at the network's stage boundaries)");
  }
}

}  // namespace endoddc::tools
