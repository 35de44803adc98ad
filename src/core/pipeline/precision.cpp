#include "endoddc/pipeline/precision.h"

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
