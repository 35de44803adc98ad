#include "endoddc/model/convex_upsample.h"

namespace endoddc::model {

namespace F = torch::nn::functional;

torch::Tensor convex_upsample(const torch::Tensor& depth, const torch::Tensor& mask, int64_t rate) {
  TORCH_CHECK(depth.dim() == 4 && depth.size(1) == 1, "convex_upsample: depth must be [B,1,h,w], got ",
              depth.sizes());
  const int64_t batch = depth.size(0), h = depth.size(2), w = depth.size(3);
  TORCH_CHECK(mask.dim() == 4 && mask.size(0) == batch && mask.size(1) == 9 * rate * rate && mask.size(2) == h &&
                  mask.size(3) == w,
              "convex_upsample: mask must be [", batch, ",", 9 * rate * rate, ",", h, ",", w, "], got ",
              mask.sizes());
  const auto weights = torch::softmax(mask.view({batch, 1, 9, rate, rate, h, w}), 2);
  const auto neighbours = F::unfold(depth, F::UnfoldFuncOptions({3, 3}).padding(1))
                              .view({batch, 1, 9, 1, 1, h, w});
  const auto up = (weights * neighbours).sum(2);  // [B,1,r,r,h,w]
  return up.permute({0, 1, 4, 2, 5, 3}).reshape({batch, 1, rate * h, rate * w});
}

}  // namespace endoddc::model
