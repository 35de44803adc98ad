// Per-stage latency of one completion: the pipeline's own pre- and post-processing around the
// network's stages (model/stage_observer.h).
#pragma once

#include <array>
#include <chrono>
#include <cstddef>
#include <memory>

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

/// Stage timer of one completion that never stalls the device's queue. On the CPU: the wall clock
/// between begin and end. On a CUDA device: a timing event recorded on the current stream at every
/// boundary, so a stage's time is the device timeline between its boundaries (where the device is
/// idle that is the host's time, where it is busy the device's), and nothing waits for the device
/// until milliseconds() reads the events, which the pipeline does after its result has reached the
/// host anyway. Disabled (PipelineOptions::stage_timing false): the network's stages are not
/// timed and the pipeline's host stages by the host clock alone, with no event at all.
class DeviceStageTimer : public model::StageObserver {
 public:
  DeviceStageTimer(torch::Device device, bool enabled);
  ~DeviceStageTimer() override;
  DeviceStageTimer(const DeviceStageTimer&) = delete;
  DeviceStageTimer& operator=(const DeviceStageTimer&) = delete;
  void begin(model::Stage stage) override;
  void end(model::Stage stage) override;
  void begin(PipelineStage stage);
  void end(PipelineStage stage);
  /// Milliseconds accumulated per stage (on a CUDA device it waits for the last recorded event).
  std::array<double, kPipelineStageCount> milliseconds();

 private:
  struct DeviceEvents;  // CUDA events; only in a CUDA build
  bool enabled_;
  std::unique_ptr<DeviceEvents> events_;  // null: the host clock
  std::array<double, kPipelineStageCount> ms_{};
  std::array<std::chrono::steady_clock::time_point, kPipelineStageCount> started_{};
};

}  // namespace endoddc::pipeline
