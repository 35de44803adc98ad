// Version-independent access to libtorch's thread-local autocast state, and the fp32 region that the
// numerically sensitive parts of the network run in under mixed precision (header-only).
#pragma once

#include <ATen/autocast_mode.h>
#include <torch/version.h>

namespace endoddc {

// libtorch 2.4 replaced the per-device functions (set_enabled, set_cpu_enabled, ...) with ones
// taking the device type; both spellings are wrapped here so the rest of the code has one.
#if TORCH_VERSION_MAJOR > 2 || (TORCH_VERSION_MAJOR == 2 && TORCH_VERSION_MINOR >= 4)
inline bool autocast_enabled(bool cuda) {
  return at::autocast::is_autocast_enabled(cuda ? at::kCUDA : at::kCPU);
}
inline void set_autocast_enabled(bool cuda, bool enabled) {
  at::autocast::set_autocast_enabled(cuda ? at::kCUDA : at::kCPU, enabled);
}
inline at::ScalarType autocast_dtype(bool cuda) { return at::autocast::get_autocast_dtype(cuda ? at::kCUDA : at::kCPU); }
inline void set_autocast_dtype(bool cuda, at::ScalarType dtype) {
  at::autocast::set_autocast_dtype(cuda ? at::kCUDA : at::kCPU, dtype);
}
#else
inline bool autocast_enabled(bool cuda) { return cuda ? at::autocast::is_enabled() : at::autocast::is_cpu_enabled(); }
inline void set_autocast_enabled(bool cuda, bool enabled) {
  cuda ? at::autocast::set_enabled(enabled) : at::autocast::set_cpu_enabled(enabled);
}
inline at::ScalarType autocast_dtype(bool cuda) {
  return cuda ? at::autocast::get_autocast_gpu_dtype() : at::autocast::get_autocast_cpu_dtype();
}
inline void set_autocast_dtype(bool cuda, at::ScalarType dtype) {
  cuda ? at::autocast::set_autocast_gpu_dtype(dtype) : at::autocast::set_autocast_cpu_dtype(dtype);
}
#endif

/// RAII: autocast off on every device while alive, previous state restored. Code inside computes
/// in the dtype of its inputs; the caller casts them to float32 first where that is the point.
class Fp32Region {
 public:
  Fp32Region() : cpu_(autocast_enabled(false)), cuda_(autocast_enabled(true)) {
    if (cpu_) set_autocast_enabled(false, false);
    if (cuda_) set_autocast_enabled(true, false);
  }
  ~Fp32Region() {
    if (cpu_) set_autocast_enabled(false, true);
    if (cuda_) set_autocast_enabled(true, true);
  }
  Fp32Region(const Fp32Region&) = delete;
  Fp32Region& operator=(const Fp32Region&) = delete;
  /// Whether any autocast was on when the region was entered (its inputs may be reduced precision).
  bool under_autocast() const { return cpu_ || cuda_; }

 private:
  bool cpu_;
  bool cuda_;
};

/// A normalisation layer (LayerNorm, GroupNorm) run outside autocast in its weights' dtype: its
/// statistics are numerically sensitive, and CPU kernels of some libtorch versions reject a
/// reduced-precision input with float32 weights. Under autocast the result is float32; the next
/// autocast layer narrows it again.
template <typename Norm>
at::Tensor forward_in_weight_dtype(Norm& norm, const at::Tensor& x) {
  const Fp32Region fp32;
  return norm->forward(x.to(norm->weight.scalar_type()));
}

/// Softmax over `dim` in float32 at least (attention weights sum to one only in adequate precision).
inline at::Tensor softmax_fp32(const at::Tensor& logits, int64_t dim) {
  const bool narrow = logits.scalar_type() == at::kBFloat16 || logits.scalar_type() == at::kHalf;
  return at::softmax(narrow ? logits.to(at::kFloat) : logits, dim);
}

}  // namespace endoddc
