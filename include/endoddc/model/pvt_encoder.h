// The hybrid encoder `former`: torchvision resnet34 layer1/layer2 followed by four PVT stages
// (patch embedding, positional embedding resized to the input, joint conv+transformer blocks).
#pragma once

#include <torch/torch.h>

#include "endoddc/model/model_options.h"
#include "endoddc/model/pvt_block.h"

namespace endoddc::model {

/// Conv2d(k 2, stride 2, bias) (`proj`) -> tokens -> LayerNorm(1e-5) (`norm`).
/// [B,Cin,H,W] -> tokens [B,(H/2)(W/2),E] (floor), with the grid size.
class PatchEmbedImpl : public torch::nn::Module {
 public:
  PatchEmbedImpl(int64_t in_channels, int64_t embed_dim);
  struct Output {
    torch::Tensor tokens;  // [B,N,E]
    int64_t height = 0, width = 0;
  };
  Output forward(const torch::Tensor& x);

 private:
  torch::nn::Conv2d proj_{nullptr};
  torch::nn::LayerNorm norm_{nullptr};
};
TORCH_MODULE(PatchEmbed);

/// The six encoder feature maps, fe2..fe7 of NETWORK.md §2.1.
struct EncoderFeatures {
  torch::Tensor fe2;  // [B,C1,H,W]      resnet layer1
  torch::Tensor fe3;  // [B,C2,H/2,W/2]  resnet layer2
  torch::Tensor fe4;  // [B,E1,H/4,W/4]  PVT stage 1
  torch::Tensor fe5;  // [B,E2,H/8,W/8]
  torch::Tensor fe6;  // [B,E3,H/16,W/16]
  torch::Tensor fe7;  // [B,E4,H/32,W/32] (floor at every stage)
};

/// Input: fe1 [B,stem_channels,H,W] float. H and W of at least 32 keep every stage non-empty.
class PvtEncoderImpl : public torch::nn::Module {
 public:
  PvtEncoderImpl(const BackboneOptions& options);
  EncoderFeatures forward(const torch::Tensor& fe1);

  /// The stored positional embedding of stage `stage` (0..3) resized (bilinear, align_corners
  /// false) to an HxW grid: [1,H*W,E]. The stored grid is used unchanged when it already matches.
  torch::Tensor positional_embedding(int stage, int64_t height, int64_t width) const;

 private:
  BackboneOptions options_;
  std::array<torch::Tensor, 4> pos_embed_;
  torch::nn::Sequential embed_layer1_{nullptr}, embed_layer2_{nullptr};
  std::array<PatchEmbed, 4> patch_embed_{PatchEmbed{nullptr}, PatchEmbed{nullptr}, PatchEmbed{nullptr},
                                         PatchEmbed{nullptr}};
  std::array<torch::nn::ModuleList, 4> blocks_;
};
TORCH_MODULE(PvtEncoder);

}  // namespace endoddc::model
