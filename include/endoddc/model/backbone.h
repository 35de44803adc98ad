// The RGB-D backbone (NETWORK.md §3): rgbd stem, hybrid PVT encoder, CBAM decoder and the four heads.
#pragma once

#include <torch/torch.h>

#include "endoddc/model/conv_blocks.h"
#include "endoddc/model/model_options.h"
#include "endoddc/model/pvt_encoder.h"

namespace endoddc::model {

struct BackboneOutput {
  torch::Tensor init_depth;  // [B,1,H/4,W/4] coarse depth (ReLU >= 0), network depth units
  torch::Tensor spn_guide;   // [B,iterations*neighbors,H,W] raw DySPN guidance
  torch::Tensor spn_conf;    // [B,1,H,W] raw confidence logits (sigmoid inside DySPN)
  torch::Tensor context;     // [B,hidden+context,H/4,W/4] raw GRU context
};

/// Input: ImageNet-normalised rgb [B,3,H,W] and raw sparse depth [B,1,H,W] (mm, 0 = missing), in the
/// model's dtype and on its device, sizes as input_rules.h (check_network_inputs; c10::Error otherwise).
class BackboneImpl : public torch::nn::Module {
 public:
  explicit BackboneImpl(const ModelOptions& options);
  BackboneOutput forward(const torch::Tensor& rgb, const torch::Tensor& sparse_depth_mm);

 private:
  ConvBlock conv1_rgb_{nullptr}, conv1_dep_{nullptr}, conv1_{nullptr};
  PvtEncoder former_{nullptr};
  torch::nn::Sequential dec6_{nullptr}, dec5_{nullptr}, dec4_{nullptr}, dec3_{nullptr}, dec2_{nullptr};
  ConvBlock gd_dec1_{nullptr}, gd_dec0_{nullptr};
  ConvBlock cf_dec1_{nullptr};
  torch::nn::Conv2d cf_dec0_{nullptr};
  ConvBlock dep_dec1_{nullptr}, dep_dec0_{nullptr};
  ConvBlock ctx_dec1_{nullptr}, ctx_dec0_{nullptr};
};
TORCH_MODULE(Backbone);

}  // namespace endoddc::model
