// Per-stage latency of one completion: the pipeline's own pre- and post-processing around the
// network's stages (model/stage_observer.h).
#pragma once

#include <array>
#include <chrono>
#include <cstddef>

#include <torch/torch.h>

#include "endoddc/model/stage_observer.h"

namespace endoddc::pipeline {

/// Stages of CompletionPipeline::complete, in order.
enum class PipelineStage { kPreprocess = 0, kBackbone, kGru, kDiffusion, kUpsample, kSpn, kPostprocess };
constexpr std::size_t kPipelineStageCount = 7;
/// "preprocess", "backbone", "gru", "diffusion", "upsample", "spn", "postprocess".
const char* stage_name(PipelineStage stage);
/// The pipeline stage of a network stage.
PipelineStage pipeline_stage(model::Stage stage);

/// Milliseconds of one completion.
struct PipelineTimings {
  std::array<double, kPipelineStageCount> stage_ms{};
  double total_ms = 0.0;  ///< wall clock of the whole call (>= the sum of the stages)
  double ms(PipelineStage stage) const { return stage_ms[static_cast<std::size_t>(stage)]; }
};

/// Wall-clock stage timer. On a CUDA device it synchronises the device at every boundary so the
/// times belong to the stage that queued the work (this costs a little throughput on a GPU; it is
/// what the figures of endoddc_bench and the evaluator mean by a stage's latency).
class DeviceStageTimer : public model::StageObserver {
 public:
  explicit DeviceStageTimer(torch::Device device);
  void begin(model::Stage stage) override;
  void end(model::Stage stage) override;
  void begin(PipelineStage stage);
  void end(PipelineStage stage);
  /// Milliseconds accumulated per stage since the last reset().
  const std::array<double, kPipelineStageCount>& milliseconds() const { return ms_; }
  void reset();

 private:
  void synchronize() const;
  torch::Device device_;
  std::array<double, kPipelineStageCount> ms_{};
  std::array<std::chrono::steady_clock::time_point, kPipelineStageCount> started_{};
};

}  // namespace endoddc::pipeline
