#include "endoddc/pipeline/stage_timer.h"

#include <torch/cuda.h>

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

DeviceStageTimer::DeviceStageTimer(torch::Device device) : device_(device) {}

void DeviceStageTimer::synchronize() const {
  if (device_.is_cuda()) torch::cuda::synchronize(device_.has_index() ? device_.index() : -1);
}

void DeviceStageTimer::begin(model::Stage stage) { begin(pipeline_stage(stage)); }
void DeviceStageTimer::end(model::Stage stage) { end(pipeline_stage(stage)); }

void DeviceStageTimer::begin(PipelineStage stage) {
  synchronize();
  started_[static_cast<std::size_t>(stage)] = std::chrono::steady_clock::now();
}

void DeviceStageTimer::end(PipelineStage stage) {
  synchronize();
  const auto i = static_cast<std::size_t>(stage);
  ms_[i] += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - started_[i]).count();
}

void DeviceStageTimer::reset() { ms_.fill(0.0); }

}  // namespace endoddc::pipeline
