#include "endoddc/model/pvt_encoder.h"

#include "endoddc/common/autocast_state.h"
#include "endoddc/model/resnet_basic_block.h"

namespace endoddc::model {

namespace nn = torch::nn;
namespace F = torch::nn::functional;

namespace {
constexpr double kPatchNormEps = 1e-5;
constexpr double kInitStd = 0.02;  // positional embeddings and Linear weights when training from scratch
}  // namespace

PatchEmbedImpl::PatchEmbedImpl(int64_t in_channels, int64_t embed_dim) {
  proj_ = register_module("proj", nn::Conv2d(nn::Conv2dOptions(in_channels, embed_dim, 2).stride(2)));
  norm_ = register_module("norm", nn::LayerNorm(nn::LayerNormOptions({embed_dim}).eps(kPatchNormEps)));
}

PatchEmbedImpl::Output PatchEmbedImpl::forward(const torch::Tensor& x) {
  const auto map = proj_->forward(x);  // [B,E,H/2,W/2]
  return {forward_in_weight_dtype(norm_, map_to_tokens(map)), map.size(2), map.size(3)};
}

PvtEncoderImpl::PvtEncoderImpl(const BackboneOptions& options) : options_(options) {
  const auto& pvt = options.pvt;
  for (int s = 0; s < 4; ++s) {
    const int64_t grid = pvt.pos_embed_grid[s];
    const int64_t slots = grid * grid + ((s == 3 && pvt.last_stage_has_cls_slot) ? 1 : 0);
    pos_embed_[s] = register_parameter("pos_embed" + std::to_string(s + 1),
                                       torch::randn({1, slots, pvt.embed_dims[s]}) * kInitStd);
  }
  embed_layer1_ = register_module(
      "embed_layer1", make_resnet_layer(options.stem_channels, options.stem_channels, options.resnet.layer1_blocks, 1));
  embed_layer2_ = register_module("embed_layer2",
                                  make_resnet_layer(options.stem_channels, options.resnet.layer2_channels,
                                                    options.resnet.layer2_blocks, 2));
  // Stochastic depth grows linearly over all blocks of all stages.
  const int64_t total_blocks = pvt.depths[0] + pvt.depths[1] + pvt.depths[2] + pvt.depths[3];
  int64_t block_index = 0;
  int64_t in_channels = options.resnet.layer2_channels;
  for (int s = 0; s < 4; ++s) {
    const auto stage = std::to_string(s + 1);
    patch_embed_[s] = register_module("patch_embed" + stage, PatchEmbed(in_channels, pvt.embed_dims[s]));
    nn::ModuleList blocks;
    for (int64_t j = 0; j < pvt.depths[s]; ++j, ++block_index) {
      const double drop = total_blocks > 1 ? pvt.drop_path_rate * block_index / (total_blocks - 1) : 0.0;
      blocks->push_back(PvtBlock(pvt.embed_dims[s], pvt.num_heads[s], pvt.mlp_ratios[s], pvt.sr_ratios[s], drop,
                                 pvt.cbam_ratio));
    }
    blocks_[s] = register_module("block" + stage, blocks);
    in_channels = pvt.embed_dims[s];
  }
  for (auto& module : modules(/*include_self=*/false)) {
    if (auto* linear = module->as<nn::Linear>()) {
      torch::NoGradGuard no_grad;
      linear->weight.normal_(0.0, kInitStd);
      linear->bias.zero_();
    }
  }
}

torch::Tensor PvtEncoderImpl::positional_embedding(int stage, int64_t height, int64_t width) const {
  const int64_t grid = options_.pvt.pos_embed_grid[stage];
  auto stored = pos_embed_[stage];  // [1,slots,E]
  if (stage == 3 && options_.pvt.last_stage_has_cls_slot) stored = stored.narrow(1, 1, grid * grid);
  if (height == grid && width == grid) return stored;
  const int64_t dim = stored.size(2);
  const auto map = stored.reshape({1, grid, grid, dim}).permute({0, 3, 1, 2});
  const auto resized = F::interpolate(map, F::InterpolateFuncOptions()
                                               .size(std::vector<int64_t>{height, width})
                                               .mode(torch::kBilinear)
                                               .align_corners(false));
  return resized.reshape({1, dim, height * width}).permute({0, 2, 1});
}

EncoderFeatures PvtEncoderImpl::forward(const torch::Tensor& fe1) {
  TORCH_CHECK(fe1.dim() == 4 && fe1.size(1) == options_.stem_channels, "PvtEncoder expects [B,",
              options_.stem_channels, ",H,W], got ", fe1.sizes());
  EncoderFeatures f;
  f.fe2 = embed_layer1_->forward(fe1);
  f.fe3 = embed_layer2_->forward(f.fe2);
  torch::Tensor x = f.fe3;
  std::array<torch::Tensor*, 4> outputs{&f.fe4, &f.fe5, &f.fe6, &f.fe7};
  for (int s = 0; s < 4; ++s) {
    auto embedded = patch_embed_[s]->forward(x);
    TORCH_CHECK(embedded.height > 0 && embedded.width > 0, "PvtEncoder: input too small for stage ", s + 1);
    auto tokens = embedded.tokens + positional_embedding(s, embedded.height, embedded.width);
    for (const auto& block : *blocks_[s]) {
      tokens = block->as<PvtBlock>()->forward(tokens, embedded.height, embedded.width);
    }
    x = tokens_to_map(tokens, embedded.height, embedded.width).contiguous();
    *outputs[s] = x;
  }
  return f;
}

}  // namespace endoddc::model
