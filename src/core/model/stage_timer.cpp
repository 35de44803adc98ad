#include "endoddc/model/stage_timer.h"

#include <torch/cuda.h>

namespace endoddc::model {

const char* stage_name(Stage stage) {
  switch (stage) {
    case Stage::kBackbone: return "backbone";
    case Stage::kGru: return "gru";
    case Stage::kDiffusion: return "diffusion";
    case Stage::kUpsample: return "upsample";
    case Stage::kSpn: return "spn";
  }
  return "unknown";
}

DeviceStageTimer::DeviceStageTimer(torch::Device device) : device_(device) {}

void DeviceStageTimer::synchronize() const {
  if (device_.is_cuda()) torch::cuda::synchronize(device_.has_index() ? device_.index() : -1);
}

void DeviceStageTimer::begin(Stage stage) {
  synchronize();
  started_[static_cast<std::size_t>(stage)] = std::chrono::steady_clock::now();
}

void DeviceStageTimer::end(Stage stage) {
  synchronize();
  const auto i = static_cast<std::size_t>(stage);
  ms_[i] += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - started_[i]).count();
}

void DeviceStageTimer::reset() { ms_.fill(0.0); }

}  // namespace endoddc::model
