// The stages of one forward pass (backbone, GRU iterations, diffusion, upsampling, SPN) and the
// observer interface through which the network reports them; timing lives in pipeline/stage_timer.h.
#pragma once

#include <cstddef>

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

}  // namespace endoddc::model
