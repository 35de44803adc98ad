#include "endoddc/pipeline/precision.h"

#include <map>
#include <mutex>
#include <utility>

#include "endoddc/common/autocast_state.h"
#include "endoddc/io/config_error.h"

namespace endoddc::pipeline {

Precision parse_precision(const std::string& name) {
  if (name == "fp32") return Precision::kFp32;
  if (name == "bf16") return Precision::kBf16;
  if (name == "fp16") return Precision::kFp16;
  throw io::ConfigError("unknown precision '" + name + "' (fp32, bf16, fp16)");
}

const char* to_string(Precision precision) {
  switch (precision) {
    case Precision::kFp32: return "fp32";
    case Precision::kBf16: return "bf16";
    case Precision::kFp16: return "fp16";
  }
  return "unknown";
}

torch::ScalarType compute_dtype(Precision precision) {
  switch (precision) {
    case Precision::kFp32: return torch::kFloat;
    case Precision::kBf16: return torch::kBFloat16;
    case Precision::kFp16: return torch::kHalf;
  }
  return torch::kFloat;
}

void check_precision_supported(Precision precision, const torch::Device& device) {
  if (precision == Precision::kFp16 && device.is_cpu()) {
    throw io::ConfigError("precision fp16 needs a CUDA device: libtorch's CPU autocast runs bf16 only");
  }
}

std::string autocast_obstacle(Precision precision, const torch::Device& device) {
  if (precision == Precision::kFp32) return "";
  try {
    check_precision_supported(precision, device);
  } catch (const io::ConfigError& e) {
    return e.what();
  }
  static std::mutex mutex;
  static std::map<std::pair<int, int>, std::string> known;
  const std::pair<int, int> key{static_cast<int>(precision), static_cast<int>(device.type())};
  std::lock_guard<std::mutex> lock(mutex);
  if (const auto found = known.find(key); found != known.end()) return found->second;
  std::string obstacle;
  try {
    torch::NoGradGuard no_grad;
    const auto options = torch::TensorOptions().device(device);
    const AutocastScope autocast(precision, device);
    const auto x = torch::ones({1, 2, 4, 4}, options);
    const auto y = torch::conv2d(x, torch::ones({2, 2, 3, 3}, options), torch::ones({2}, options), 1, 1);
    const auto z = torch::linear(y.flatten(1), torch::ones({3, 32}, options));
    (void)torch::matmul(z, torch::ones({3, 2}, options)).sum().item<float>();
  } catch (const c10::Error& e) {
    obstacle = e.what_without_backtrace();
  }
  known[key] = obstacle;
  return obstacle;
}

AutocastScope::AutocastScope(Precision precision, const torch::Device& device) {
  if (precision == Precision::kFp32) return;
  check_precision_supported(precision, device);
  active_ = true;
  cuda_ = device.is_cuda();
  was_enabled_ = autocast_enabled(cuda_);
  previous_dtype_ = autocast_dtype(cuda_);
  set_autocast_dtype(cuda_, compute_dtype(precision));
  set_autocast_enabled(cuda_, true);
}

AutocastScope::~AutocastScope() {
  if (!active_) return;
  set_autocast_enabled(cuda_, was_enabled_);
  set_autocast_dtype(cuda_, previous_dtype_);
  // Autocast caches fp32 -> reduced casts of the weights for the outermost region only.
  if (!was_enabled_) at::autocast::clear_cache();
}

}  // namespace endoddc::pipeline
