// DySPN refinement `prop_layer` (NETWORK.md §7): deformable 5-tap propagation with per-iteration
// learned offsets and affinities, re-injecting the sparse depth softly at every iteration.
#pragma once

#include <torch/torch.h>

#include "endoddc/model/model_options.h"

namespace endoddc::model {

class DyspnImpl : public torch::nn::Module {
 public:
  explicit DyspnImpl(const SpnOptions& options);

  /// depth [B,1,H,W] (mm), guide [B,iterations*5,H,W], sparse_depth [B,1,H,W] (mm, 0 = missing),
  /// confidence [B,1,H,W] logits -> refined depth [B,1,H,W]. Computed in float32 whatever the input
  /// dtype (the sampling grid needs it), returned in float32.
  torch::Tensor forward(const torch::Tensor& depth, const torch::Tensor& guide, const torch::Tensor& sparse_depth,
                        const torch::Tensor& confidence);

 private:
  SpnOptions options_;
  torch::nn::Conv2d conv_offset_aff_{nullptr};
  torch::Tensor offset_3x3_;  // [5,1,1,2] fixed (x, y) base offsets: the cross and the centre
};
TORCH_MODULE(Dyspn);

}  // namespace endoddc::model
