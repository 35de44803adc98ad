// The online self-check: does the network beat the sensor's own points on this frame?
//
// A completion that is worse than filling each pixel from its nearest sparse sample is a hazard on
// a robot, and a network can be far worse on scenes unlike its training data (DESIGN.md §6). The
// pipeline cannot see ground truth, but it can hold some of its sparse samples back: it completes
// with the rest and compares both the network's depth and nearest fill (from the same kept
// samples) with the held-out samples. Those errors estimate the true ones on this frame.
//
// The held-out samples are spatially uniform: the image is tiled into square cells of about
// H*W / (fraction * N) pixels (so a uniform cloud puts about one sample of every 1/fraction in
// each), and each occupied cell gives up one sample, chosen by a hash of the seed, the frame and
// the pixel. The frame enters through a hash of its samples (positions and depths), so the choice
// is a function of the frame and the seed alone (the same frame, the same split: a replay or an
// evaluation of a recording reproduces it), yet a fixed-pattern sensor (a ToF grid) gives a
// different cell member to the check on every frame whose depths differ, and over a sequence every
// sample is checked. Clustered samples (stereo) are not held out in proportion to their density.
//
// The verdict compares mean absolute errors at the held-out samples: with a handful of them MAE
// is the steadier estimate, and it is the metric the evaluator's truth uses (eval/evaluator.h).
//
// Cost: the published depth is completed from the kept samples only (about 1 - fraction of them).
#pragma once

#include <cstdint>
#include <string>

#include <torch/torch.h>

#include "endoddc/io/config_error.h"

namespace endoddc::pipeline {

/// What to publish when the self-check finds the network worse than nearest fill on a frame.
enum class Fallback {
  kNone,     ///< the network's depth regardless (the verdict is still reported)
  kNearest,  ///< nearest fill from every sparse sample (held-out ones included)
};
const char* to_string(Fallback v);
/// "none" or "nearest"; throws io::ConfigError otherwise.
Fallback parse_fallback(const std::string& name);

struct SelfCheckOptions {
  bool enabled = false;            ///< off in the core's default; the nodelet turns it on
  double holdout_fraction = 0.1;   ///< share of the sparse samples held out, in (0, 0.5]
  int64_t min_held_out = 5;        ///< frames with fewer held-out samples are not checked
  uint64_t seed = 0x5e1fc4ec;      ///< of the held-out choice
  Fallback fallback = Fallback::kNone;
  /// Frames in a row with the network worse than nearest fill before SelfCheckMonitor warns.
  int64_t warn_after_frames = 5;

  /// Throws io::ConfigError naming the field ("self_check.holdout_fraction ...").
  void validate() const;
};

template <typename V>
void visit(V& v, SelfCheckOptions& o) {
  v.field("enabled", o.enabled);
  v.field("holdout_fraction", o.holdout_fraction);
  v.field("min_held_out", o.min_held_out);
  v.field("seed", o.seed);
  v.enum_field("fallback", o.fallback, parse_fallback);
  v.field("warn_after_frames", o.warn_after_frames);
}

/// The sparse samples split into those the network gets and those held out.
struct SelfCheckSplit {
  torch::Tensor kept_mm;  ///< [1,H,W] float32 mm, the held-out samples set to 0
  torch::Tensor held;     ///< [1,H,W] bool, the held-out samples
  int64_t held_count = 0;
};
/// Splits sparse depth [1,H,W] (mm, > kValidDepthThresholdMm = a sample) as described above.
/// With fewer than two samples nothing is held out.
SelfCheckSplit split_for_self_check(const torch::Tensor& sparse_mm, double holdout_fraction, uint64_t seed);
/// The split CompletionPipeline makes with these options: none (every sample kept, held_count 0)
/// when the check is disabled or would hold out fewer than min_held_out samples.
SelfCheckSplit split_for_self_check(const torch::Tensor& sparse_mm, const SelfCheckOptions& options);

/// One frame's verdict (CompletionResult::self_check).
struct SelfCheckResult {
  bool checked = false;          ///< false: disabled, or too few samples to hold out
  int64_t held_out = 0;          ///< samples held out (and compared where the network's depth is valid)
  double model_mae_mm = 0.0;     ///< network's depth vs the held-out samples
  double model_rmse_mm = 0.0;
  double nearest_mae_mm = 0.0;   ///< nearest fill from the kept samples vs the held-out samples
  double nearest_rmse_mm = 0.0;
  bool model_worse = false;      ///< model_mae_mm > nearest_mae_mm (the verdict)
  bool fallback_used = false;    ///< the published depth is the fallback's, not the network's
};

/// Counts frames in a row with the network worse than nearest fill (unchecked frames neither
/// extend nor end a run), for the nodelet's diagnostics.
class SelfCheckMonitor {
 public:
  explicit SelfCheckMonitor(int64_t warn_after_frames) : warn_after_(warn_after_frames) {}
  void add(const SelfCheckResult& frame);
  int64_t worse_in_a_row() const { return worse_in_a_row_; }
  bool warning() const { return worse_in_a_row_ >= warn_after_; }
  int64_t checked_frames() const { return checked_; }
  int64_t worse_frames() const { return worse_; }
  int64_t fallback_frames() const { return fallbacks_; }

 private:
  int64_t warn_after_;
  int64_t worse_in_a_row_ = 0, checked_ = 0, worse_ = 0, fallbacks_ = 0;
};

}  // namespace endoddc::pipeline
