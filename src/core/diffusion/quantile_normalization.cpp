#include "endoddc/diffusion/quantile_normalization.h"

#include <algorithm>
#include <vector>

#include "endoddc/common/autocast_state.h"

namespace endoddc::diffusion {
namespace {

// [B] or [1] -> [B or 1, 1, ..., 1] with the rank of `like`, so it broadcasts over a sample.
torch::Tensor per_sample_view(const torch::Tensor& v, const torch::Tensor& like) {
  TORCH_CHECK(v.dim() == 1 && (v.size(0) == 1 || (like.dim() >= 1 && v.size(0) == like.size(0))),
              "quantile range must have shape [B] or [1] for a map of shape ", like.sizes(), ", got ",
              v.sizes());
  std::vector<int64_t> shape(static_cast<size_t>(std::max<int64_t>(like.dim(), 1)), 1);
  shape[0] = v.size(0);
  return v.reshape(shape);
}

}  // namespace

QuantileRange quantile_range(const torch::Tensor& x, double q_low, double q_high, diffusion::QuantileScope scope) {
  TORCH_CHECK(x.defined() && x.numel() > 0, "quantile_range: empty tensor");
  TORCH_CHECK(x.is_floating_point(), "quantile_range: floating-point tensor expected, got ", x.scalar_type());
  TORCH_CHECK(q_low >= 0.0 && q_low < q_high && q_high <= 1.0,
              "quantile_range: need 0 <= q_low < q_high <= 1, got ", q_low, ", ", q_high);
  // torch::quantile takes float32/float64 only: reduced precision is sorted in float32.
  const Fp32Region fp32;
  const bool reduced = x.scalar_type() != torch::kFloat32 && x.scalar_type() != torch::kFloat64;
  const auto values = reduced ? x.to(torch::kFloat32) : x;
  // The levels carry the map's dtype, as torch.quantile(x, float) builds them in the reference.
  // They are filled on the map's device: a tensor built on the host would be a copy from pageable
  // memory, which synchronises the stream and so cannot be captured in a CUDA graph.
  const auto levels = torch::cat({torch::full({1}, q_low, values.options()), torch::full({1}, q_high, values.options())});
  torch::Tensor low, high;  // [1] or [B]
  if (scope == diffusion::QuantileScope::kBatch) {
    const auto q = torch::quantile(values.reshape({-1}), levels);  // [2]
    low = q.slice(0, 0, 1);
    high = q.slice(0, 1, 2);
  } else {
    TORCH_CHECK(x.dim() >= 1, "quantile_range: per-sample scope needs a batch dimension");
    const auto q = torch::quantile(values.reshape({x.size(0), -1}), levels, /*dim=*/1);  // [2, B]
    low = q[0];
    high = q[1];
  }
  // Under autocast the range stays float32, so normalize() and denormalize() compute in float32 too
  // (type promotion); a model cast to a reduced dtype as a whole gets the range in that dtype.
  if (reduced && !fp32.under_autocast()) return {low.to(x.scalar_type()), high.to(x.scalar_type())};
  return {low, high};
}

torch::Tensor normalize(const torch::Tensor& x, const QuantileRange& range) {
  const auto low = per_sample_view(range.low, x);
  const auto span = (per_sample_view(range.high, x) - low).clamp_min(kMinQuantileSpan);
  return ((x - low) / span - 0.5) * 2.0;
}

torch::Tensor denormalize(const torch::Tensor& y, const QuantileRange& range) {
  const auto low = per_sample_view(range.low, y);
  const auto span = per_sample_view(range.high, y) - low;
  return (y / 2.0 + 0.5) * span + low;
}

}  // namespace endoddc::diffusion
