#include "endoddc/pipeline/self_check.h"

#include <cmath>
#include <cstring>
#include <limits>
#include <unordered_map>

#include "endoddc/common/depth_constants.h"
#include "endoddc/data/random.h"

namespace endoddc::pipeline {

const char* to_string(Fallback v) { return v == Fallback::kNearest ? "nearest" : "none"; }

Fallback parse_fallback(const std::string& name) {
  if (name == "none") return Fallback::kNone;
  if (name == "nearest") return Fallback::kNearest;
  throw io::ConfigError("unknown fallback '" + name + "' (known: none, nearest)");
}

void SelfCheckOptions::validate() const {
  auto fail = [](const std::string& what) { throw io::ConfigError("pipeline option 'self_check." + what); };
  if (!(holdout_fraction > 0.0 && holdout_fraction <= 0.5)) fail("holdout_fraction' must be in (0, 0.5]");
  if (min_held_out < 1) fail("min_held_out' must be >= 1");
  if (warn_after_frames < 1) fail("warn_after_frames' must be >= 1");
  if (fallback != Fallback::kNone && !enabled) fail("fallback' needs self_check.enabled: true");
}

SelfCheckSplit split_for_self_check(const torch::Tensor& sparse_mm, double holdout_fraction, uint64_t seed) {
  TORCH_CHECK(sparse_mm.dim() == 3 && sparse_mm.size(0) == 1, "split_for_self_check: sparse depth must be [1,H,W]");
  const auto depth = sparse_mm.to(torch::kCPU, torch::kFloat).contiguous();
  const int64_t height = depth.size(1), width = depth.size(2);
  SelfCheckSplit split;
  split.held = torch::zeros({1, height, width}, torch::kBool);
  const auto samples = (depth[0] > kValidDepthThresholdMm).nonzero();  // [N,2] (y, x)
  const int64_t count = samples.size(0);
  if (count >= 2) {
    const auto yx = samples.accessor<int64_t, 2>();
    const auto depth_data = depth.accessor<float, 3>();
    // The frame's own key: its sample positions and depths.
    uint64_t frame_key = seed;
    for (int64_t i = 0; i < count; ++i) {
      const int64_t y = yx[i][0], x = yx[i][1];
      uint32_t bits = 0;
      const float value = depth_data[0][y][x];
      std::memcpy(&bits, &value, sizeof bits);
      frame_key = data::mix_seed(frame_key ^ bits, static_cast<uint64_t>(y * width + x));
    }
    const double wanted = std::max(1.0, holdout_fraction * static_cast<double>(count));
    const auto cell = std::max<int64_t>(1, static_cast<int64_t>(std::sqrt(static_cast<double>(height * width) / wanted)));
    const int64_t columns = (width + cell - 1) / cell;
    // Per cell, the sample with the smallest hash of (seed, pixel).
    std::unordered_map<int64_t, std::pair<uint64_t, int64_t>> chosen;
    for (int64_t i = 0; i < count; ++i) {
      const int64_t y = yx[i][0], x = yx[i][1];
      const uint64_t priority = data::mix_seed(frame_key, static_cast<uint64_t>(y * width + x));
      const int64_t key = (y / cell) * columns + x / cell;
      const auto it = chosen.find(key);
      if (it == chosen.end() || priority < it->second.first) chosen[key] = {priority, y * width + x};
    }
    // Never hold out every sample.
    if (static_cast<int64_t>(chosen.size()) >= count) chosen.erase(chosen.begin());
    auto held = split.held.view({-1});
    auto held_data = held.data_ptr<bool>();
    for (const auto& [key, entry] : chosen) held_data[entry.second] = true;
    split.held_count = static_cast<int64_t>(chosen.size());
  }
  split.kept_mm = depth.masked_fill(split.held, 0.0f);
  return split;
}

SelfCheckSplit split_for_self_check(const torch::Tensor& sparse_mm, const SelfCheckOptions& options) {
  if (options.enabled) {
    auto split = split_for_self_check(sparse_mm, options.holdout_fraction, options.seed);
    if (split.held_count >= options.min_held_out) return split;
  }
  SelfCheckSplit none;
  none.kept_mm = sparse_mm.to(torch::kCPU, torch::kFloat).contiguous();
  none.held = torch::zeros_like(none.kept_mm, torch::kBool);
  return none;
}

void SelfCheckMonitor::add(const SelfCheckResult& frame) {
  if (!frame.checked) return;
  ++checked_;
  if (frame.fallback_used) ++fallbacks_;
  if (frame.model_worse) {
    ++worse_;
    ++worse_in_a_row_;
  } else {
    worse_in_a_row_ = 0;
  }
}

}  // namespace endoddc::pipeline
