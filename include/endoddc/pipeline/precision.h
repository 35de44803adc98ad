// Numerical precision of a completion: fp32, or mixed precision through libtorch's autocast.
//
// Mixed precision keeps the weights in fp32 and lets autocast run the convolutions, linear layers
// and matrix products in bf16 or fp16, while the parts whose results depend on exact values stay in
// fp32 inside the network (common/fp32_region.h: the timestep embedding, the quantile
// normalisation, DySPN). Where a libtorch lacks autocast for a device and dtype (the CPU
// has bf16 only), the choice is rejected with a message instead of casting every weight.
#pragma once

#include <string>

#include <torch/torch.h>

namespace endoddc::pipeline {

enum class Precision { kFp32, kBf16, kFp16 };

/// "fp32" | "bf16" | "fp16"; throws io::ConfigError otherwise.
Precision parse_precision(const std::string& name);
const char* to_string(Precision precision);
/// The reduced dtype of a precision (kFloat for kFp32).
torch::ScalarType compute_dtype(Precision precision);
/// Throws io::ConfigError when autocast cannot run `precision` on `device` (fp16 on the CPU).
void check_precision_supported(Precision precision, const torch::Device& device);
/// Why this libtorch's autocast cannot run `precision` on `device`, found by running a
/// convolution, a linear layer and a matrix product under it once (cached per precision and device
/// type), or "" when it can. A build whose CPU autocast lacks a kernel says so here, not as a
/// c10::Error at the first frame.
std::string autocast_obstacle(Precision precision, const torch::Device& device);

/// RAII: autocast for `device`'s type at `precision` while alive (nothing for kFp32); restores the
/// previous state. Thread-local, like autocast itself.
class AutocastScope {
 public:
  AutocastScope(Precision precision, const torch::Device& device);
  ~AutocastScope();
  AutocastScope(const AutocastScope&) = delete;
  AutocastScope& operator=(const AutocastScope&) = delete;

 private:
  bool active_ = false;
  bool cuda_ = false;
  bool was_enabled_ = false;
  torch::ScalarType previous_dtype_ = torch::kFloat;
};

}  // namespace endoddc::pipeline
