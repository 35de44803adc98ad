// Per-stage latency of one forward pass (backbone, GRU iterations, diffusion, upsampling, SPN).
#pragma once

#include <array>
#include <chrono>
#include <cstddef>

#include <torch/torch.h>

namespace endoddc::model {

enum class Stage { kBackbone = 0, kGru, kDiffusion, kUpsample, kSpn };
constexpr std::size_t kStageCount = 5;
/// "backbone", "gru", "diffusion", "upsample", "spn".
const char* stage_name(Stage stage);

/// Receives the begin/end of every stage of a forward pass. Optional: the model runs without one.
class StageObserver {
 public:
  virtual ~StageObserver() = default;
  virtual void begin(Stage stage) = 0;
  virtual void end(Stage stage) = 0;
};

/// RAII begin/end on an optional observer.
class ScopedStage {
 public:
  ScopedStage(StageObserver* observer, Stage stage) : observer_(observer), stage_(stage) {
    if (observer_) observer_->begin(stage_);
  }
  ~ScopedStage() {
    if (observer_) observer_->end(stage_);
  }
  ScopedStage(const ScopedStage&) = delete;
  ScopedStage& operator=(const ScopedStage&) = delete;

 private:
  StageObserver* observer_;
  Stage stage_;
};

/// Wall-clock stage timer. On a CUDA device it synchronises the device at every boundary so the
/// times belong to the stage that queued the work (this costs a little throughput: use it for
/// measurement, not in production loops).
class DeviceStageTimer : public StageObserver {
 public:
  explicit DeviceStageTimer(torch::Device device);
  void begin(Stage stage) override;
  void end(Stage stage) override;
  /// Milliseconds accumulated per stage since the last reset().
  const std::array<double, kStageCount>& milliseconds() const { return ms_; }
  void reset();

 private:
  void synchronize() const;
  torch::Device device_;
  std::array<double, kStageCount> ms_{};
  std::array<std::chrono::steady_clock::time_point, kStageCount> started_{};
};

}  // namespace endoddc::model
