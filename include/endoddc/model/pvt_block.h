// One block of the hybrid PVT encoder (CompletionFormer's joint convolution + transformer block):
// a spatial-reduction-attention transformer branch and a CBAM branch, fused by a 3x3 convolution.
#pragma once

#include <torch/torch.h>

#include "endoddc/model/cbam.h"

namespace endoddc::model {

/// Multi-head attention whose keys/values come from a grid reduced `sr_ratio` times by a strided
/// convolution (`sr`) + LayerNorm(1e-5) (`norm`), both absent when sr_ratio == 1.
/// Tokens [B,N,C] on an HxW grid -> [B,N,C].
class SpatialReductionAttentionImpl : public torch::nn::Module {
 public:
  SpatialReductionAttentionImpl(int64_t dim, int64_t num_heads, int64_t sr_ratio);
  torch::Tensor forward(const torch::Tensor& tokens, int64_t height, int64_t width);

 private:
  int64_t num_heads_;
  int64_t sr_ratio_;
  double scale_;
  torch::nn::Linear q_{nullptr}, kv_{nullptr}, proj_{nullptr};
  torch::nn::Conv2d sr_{nullptr};
  torch::nn::LayerNorm norm_{nullptr};
};
TORCH_MODULE(SpatialReductionAttention);

/// Linear(C, rC) -> exact GELU -> Linear(rC, C) (`fc1`, `fc2`).
class PvtMlpImpl : public torch::nn::Module {
 public:
  PvtMlpImpl(int64_t dim, int64_t hidden);
  torch::Tensor forward(const torch::Tensor& x);

 private:
  torch::nn::Linear fc1_{nullptr}, fc2_{nullptr};
};
TORCH_MODULE(PvtMlp);

/// t = x + DropPath(SRA(LN1 x)); t = t + DropPath(MLP(LN2 t)); out = conv3x3([t; CBAM(x)]).
/// No residual around the fusion. Tokens [B,N,C] on an HxW grid -> [B,N,C].
class PvtBlockImpl : public torch::nn::Module {
 public:
  PvtBlockImpl(int64_t dim, int64_t num_heads, int64_t mlp_ratio, int64_t sr_ratio, double drop_path,
               int64_t cbam_ratio);
  torch::Tensor forward(const torch::Tensor& tokens, int64_t height, int64_t width);

 private:
  torch::Tensor drop_path(const torch::Tensor& x) const;

  double drop_path_;
  torch::nn::LayerNorm norm1_{nullptr}, norm2_{nullptr};
  SpatialReductionAttention attn_{nullptr};
  PvtMlp mlp_{nullptr};
  CbamBlock resblock_{nullptr};
  torch::nn::Conv2d concat_conv_{nullptr};
};
TORCH_MODULE(PvtBlock);

/// [B,N,C] tokens of an HxW grid <-> [B,C,H,W] maps.
torch::Tensor tokens_to_map(const torch::Tensor& tokens, int64_t height, int64_t width);
torch::Tensor map_to_tokens(const torch::Tensor& map);

}  // namespace endoddc::model
