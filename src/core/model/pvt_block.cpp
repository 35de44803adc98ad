#include "endoddc/model/pvt_block.h"

#include <cmath>

#include "endoddc/common/autocast_state.h"

namespace endoddc::model {

namespace nn = torch::nn;

namespace {
constexpr double kBlockNormEps = 1e-6;      // LN1/LN2 of every block
constexpr double kReductionNormEps = 1e-5;  // LayerNorm after the SR convolution
}  // namespace

torch::Tensor tokens_to_map(const torch::Tensor& tokens, int64_t height, int64_t width) {
  TORCH_CHECK(tokens.dim() == 3 && tokens.size(1) == height * width, "tokens_to_map: expected [B,", height * width,
              ",C], got ", tokens.sizes());
  return tokens.transpose(1, 2).reshape({tokens.size(0), tokens.size(2), height, width});
}

torch::Tensor map_to_tokens(const torch::Tensor& map) { return map.flatten(2).transpose(1, 2); }

SpatialReductionAttentionImpl::SpatialReductionAttentionImpl(int64_t dim, int64_t num_heads, int64_t sr_ratio)
    : num_heads_(num_heads), sr_ratio_(sr_ratio) {
  TORCH_CHECK(dim % num_heads == 0, "SpatialReductionAttention: dim ", dim, " not divisible by heads ", num_heads);
  scale_ = 1.0 / std::sqrt(static_cast<double>(dim / num_heads));
  q_ = register_module("q", nn::Linear(dim, dim));
  kv_ = register_module("kv", nn::Linear(dim, 2 * dim));
  proj_ = register_module("proj", nn::Linear(dim, dim));
  if (sr_ratio > 1) {
    sr_ = register_module("sr", nn::Conv2d(nn::Conv2dOptions(dim, dim, sr_ratio).stride(sr_ratio)));
    norm_ = register_module(
        "norm", nn::LayerNorm(nn::LayerNormOptions({dim}).eps(kReductionNormEps)));
  }
}

torch::Tensor SpatialReductionAttentionImpl::forward(const torch::Tensor& tokens, int64_t height, int64_t width) {
  const int64_t batch = tokens.size(0), count = tokens.size(1), dim = tokens.size(2);
  const int64_t head_dim = dim / num_heads_;
  const auto q = q_->forward(tokens).reshape({batch, count, num_heads_, head_dim}).permute({0, 2, 1, 3});
  torch::Tensor reduced = tokens;  // [B,M,C], M = keys
  if (sr_ratio_ > 1) {
    reduced = forward_in_weight_dtype(norm_, map_to_tokens(sr_->forward(tokens_to_map(tokens, height, width))));
  }
  // kv channels are laid out (2, heads, head_dim): keys first, then values.
  const auto kv = kv_->forward(reduced).reshape({batch, -1, 2, num_heads_, head_dim}).permute({2, 0, 3, 1, 4});
  const auto k = kv[0], v = kv[1];  // [B,heads,M,d]
  const auto attention = softmax_fp32(torch::matmul(q, k.transpose(-2, -1)) * scale_, -1);
  const auto out = torch::matmul(attention.to(v.scalar_type()), v).transpose(1, 2).reshape({batch, count, dim});
  return proj_->forward(out);
}

PvtMlpImpl::PvtMlpImpl(int64_t dim, int64_t hidden) {
  fc1_ = register_module("fc1", nn::Linear(dim, hidden));
  fc2_ = register_module("fc2", nn::Linear(hidden, dim));
}

torch::Tensor PvtMlpImpl::forward(const torch::Tensor& x) { return fc2_->forward(torch::gelu(fc1_->forward(x))); }

PvtBlockImpl::PvtBlockImpl(int64_t dim, int64_t num_heads, int64_t mlp_ratio, int64_t sr_ratio, double drop_path,
                           int64_t cbam_ratio)
    : drop_path_(drop_path) {
  norm1_ = register_module("norm1", nn::LayerNorm(nn::LayerNormOptions({dim}).eps(kBlockNormEps)));
  attn_ = register_module("attn", SpatialReductionAttention(dim, num_heads, sr_ratio));
  norm2_ = register_module("norm2", nn::LayerNorm(nn::LayerNormOptions({dim}).eps(kBlockNormEps)));
  mlp_ = register_module("mlp", PvtMlp(dim, dim * mlp_ratio));
  resblock_ = register_module("resblock", CbamBlock(dim, cbam_ratio));
  concat_conv_ = register_module("concat_conv",
                                 nn::Conv2d(nn::Conv2dOptions(2 * dim, dim, 3).padding(1).bias(false)));
}

torch::Tensor PvtBlockImpl::drop_path(const torch::Tensor& x) const {
  if (!is_training() || drop_path_ <= 0.0) return x;
  // Stochastic depth: drop the whole residual branch per sample, rescale the kept ones.
  const double keep = 1.0 - drop_path_;
  const auto mask = torch::empty({x.size(0), 1, 1}, x.options()).bernoulli_(keep);
  return x * mask / keep;
}

torch::Tensor PvtBlockImpl::forward(const torch::Tensor& tokens, int64_t height, int64_t width) {
  auto t = tokens + drop_path(attn_->forward(forward_in_weight_dtype(norm1_, tokens), height, width));
  t = t + drop_path(mlp_->forward(forward_in_weight_dtype(norm2_, t)));
  const auto cnn = resblock_->forward(tokens_to_map(tokens, height, width));  // CBAM sees the block input
  const auto fused = concat_conv_->forward(torch::cat({tokens_to_map(t, height, width), cnn}, 1));
  return map_to_tokens(fused);
}

}  // namespace endoddc::model
