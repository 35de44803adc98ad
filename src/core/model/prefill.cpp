#include "endoddc/model/prefill.h"

#include <vector>

#include "endoddc/data/baselines.h"
#include "endoddc/data/triangulated_fill.h"

namespace endoddc::model {

torch::Tensor prefill_depth(const torch::Tensor& sparse_depth_mm, PrefillSource source) {
  if (source == PrefillSource::kNone) return sparse_depth_mm;
  TORCH_CHECK(sparse_depth_mm.dim() == 4 && sparse_depth_mm.size(1) == 1,
              "prefill_depth: sparse depth must be [B,1,H,W], got ", sparse_depth_mm.sizes());
  const auto sparse = sparse_depth_mm.detach();
  std::vector<torch::Tensor> filled;
  filled.reserve(static_cast<size_t>(sparse.size(0)));
  for (int64_t b = 0; b < sparse.size(0); ++b) {
    const auto one = sparse[b];  // [1,H,W]
    switch (source) {
      case PrefillSource::kNearest: filled.push_back(data::nearest_fill(one)); break;
      case PrefillSource::kLinear: filled.push_back(data::linear_fill(one)); break;
      case PrefillSource::kIpBasic: filled.push_back(data::ip_basic_fill(one, data::ip_basic_options_for(one))); break;
      case PrefillSource::kNone: filled.push_back(one); break;
    }
  }
  return torch::stack(filled).to(sparse_depth_mm.options());
}

}  // namespace endoddc::model
