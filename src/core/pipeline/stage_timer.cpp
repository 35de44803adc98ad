#include "endoddc/pipeline/stage_timer.h"

#include <vector>

#ifdef ENDODDC_WITH_CUDA
#include <ATen/cuda/CUDAEvent.h>
#include <c10/cuda/CUDAFunctions.h>
#include <c10/cuda/CUDAStream.h>
#include <cuda_runtime_api.h>
#endif

namespace endoddc::pipeline {

const char* stage_name(PipelineStage stage) {
  switch (stage) {
    case PipelineStage::kPreprocess: return "preprocess";
    case PipelineStage::kBackbone: return "backbone";
    case PipelineStage::kGru: return "gru";
    case PipelineStage::kDiffusion: return "diffusion";
    case PipelineStage::kUpsample: return "upsample";
    case PipelineStage::kSpn: return "spn";
    case PipelineStage::kPostprocess: return "postprocess";
  }
  return "unknown";
}

PipelineStage pipeline_stage(model::Stage stage) {
  switch (stage) {
    case model::Stage::kBackbone: return PipelineStage::kBackbone;
    case model::Stage::kGru: return PipelineStage::kGru;
    case model::Stage::kDiffusion: return PipelineStage::kDiffusion;
    case model::Stage::kUpsample: return PipelineStage::kUpsample;
    case model::Stage::kSpn: return PipelineStage::kSpn;
  }
  return PipelineStage::kBackbone;
}

#ifdef ENDODDC_WITH_CUDA

// One interval per begin/end pair; a stage may run several times in a frame.
struct DeviceStageTimer::DeviceEvents {
  struct Interval {
    std::size_t stage;
    std::unique_ptr<at::cuda::CUDAEvent> start, stop;
  };
  std::vector<Interval> intervals;
  std::array<std::ptrdiff_t, kPipelineStageCount> open{};  // index into intervals + 1, 0 = none
  c10::DeviceIndex device = -1;

  // On the stream the pipeline's work is queued on: the current one of its device.
  std::unique_ptr<at::cuda::CUDAEvent> recorded() const {
    auto event = std::make_unique<at::cuda::CUDAEvent>(cudaEventDefault);  // timing on
    event->record(c10::cuda::getCurrentCUDAStream(device));
    return event;
  }
};

#else

struct DeviceStageTimer::DeviceEvents {};

#endif

DeviceStageTimer::DeviceStageTimer(torch::Device device, bool enabled) : enabled_(enabled) {
#ifdef ENDODDC_WITH_CUDA
  if (enabled_ && device.is_cuda()) {
    events_ = std::make_unique<DeviceEvents>();
    events_->device = device.has_index() ? device.index() : c10::cuda::current_device();
  }
#else
  (void)device;
#endif
}

DeviceStageTimer::~DeviceStageTimer() = default;

void DeviceStageTimer::begin(model::Stage stage) {
  if (enabled_) begin(pipeline_stage(stage));
}
void DeviceStageTimer::end(model::Stage stage) {
  if (enabled_) end(pipeline_stage(stage));
}

void DeviceStageTimer::begin(PipelineStage stage) {
  const auto i = static_cast<std::size_t>(stage);
#ifdef ENDODDC_WITH_CUDA
  if (events_) {
    events_->intervals.push_back({i, events_->recorded(), nullptr});
    events_->open[i] = static_cast<std::ptrdiff_t>(events_->intervals.size());
    return;
  }
#endif
  started_[i] = std::chrono::steady_clock::now();
}

void DeviceStageTimer::end(PipelineStage stage) {
  const auto i = static_cast<std::size_t>(stage);
#ifdef ENDODDC_WITH_CUDA
  if (events_) {
    if (events_->open[i] > 0) events_->intervals[events_->open[i] - 1].stop = events_->recorded();
    events_->open[i] = 0;
    return;
  }
#endif
  ms_[i] += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - started_[i]).count();
}

std::array<double, kPipelineStageCount> DeviceStageTimer::milliseconds() {
#ifdef ENDODDC_WITH_CUDA
  if (events_) {
    std::array<double, kPipelineStageCount> ms{};
    for (auto& interval : events_->intervals) {
      if (!interval.stop) continue;
      interval.stop->synchronize();  // recorded after its start on the same stream
      ms[interval.stage] += interval.start->elapsed_time(*interval.stop);
    }
    return ms;
  }
#endif
  return ms_;
}

}  // namespace endoddc::pipeline
