#include "endoddc/diffusion/diffusion_unet.h"

#include <stdexcept>
#include <string>
#include <utility>

#include "endoddc/common/autocast_state.h"

namespace endoddc::diffusion {
namespace {

void require(bool ok, const std::string& what) {
  if (!ok) throw std::invalid_argument("DiffusionUnet: " + what);
}

void validate(const diffusion::UnetOptions& o, int64_t in_channels, int64_t out_channels) {
  require(!o.channel_mult.empty(), "channel_mult must not be empty");
  require(o.channels > 0 && o.num_res_blocks >= 1 && o.groups >= 1, "channels, num_res_blocks and groups must be positive");
  require(in_channels > 0 && out_channels > 0, "in/out channels must be positive");
  require(o.channels % o.groups == 0, "channels must be divisible by groups");
  for (auto m : o.channel_mult) {
    require(m >= 1 && (o.channels * m) % o.groups == 0, "every level width must be divisible by groups");
  }
  require(o.dropout >= 0.0 && o.dropout < 1.0, "dropout must be in [0, 1)");
  require(o.channel_mult.size() < 31, "too many levels");
}

torch::nn::GroupNorm group_norm(int64_t groups, int64_t channels) {
  return torch::nn::GroupNorm(
      torch::nn::GroupNormOptions(groups, channels).eps(kUnetGroupNormEps).affine(true));
}

torch::nn::Conv2d conv3x3(int64_t in, int64_t out) {
  return torch::nn::Conv2d(torch::nn::Conv2dOptions(in, out, 3).stride(1).padding(1).bias(true));
}

}  // namespace

TimestepEmbedderImpl::TimestepEmbedderImpl(int64_t channels, int64_t temb_channels) : channels_(channels) {
  dense_ = register_module("dense", torch::nn::ModuleList(torch::nn::Linear(channels, temb_channels),
                                                          torch::nn::Linear(temb_channels, temb_channels)));
}

torch::Tensor TimestepEmbedderImpl::forward(const torch::Tensor& t) {
  const auto& dense0 = dense_[0]->as<torch::nn::Linear>();
  // The float32 embedding enters the layers in their dtype (autocast narrows it itself).
  auto h = dense0->forward(timestep_embedding(t, channels_).to(dense0->weight.scalar_type()));
  return dense_[1]->as<torch::nn::Linear>()->forward(swish(h));
}

UnetLevelImpl::UnetLevelImpl(std::vector<ResnetBlock> blocks, std::vector<AttnBlock> attns, Resample resample,
                             int64_t resample_channels)
    : blocks_(std::move(blocks)), attns_(std::move(attns)), resample_(resample) {
  TORCH_CHECK(attns_.empty() || attns_.size() == blocks_.size(),
              "UnetLevel: attention needs one AttnBlock per ResnetBlock");
  auto block_list = register_module("block", torch::nn::ModuleList());
  for (const auto& b : blocks_) block_list->push_back(b);
  auto attn_list = register_module("attn", torch::nn::ModuleList());
  for (const auto& a : attns_) attn_list->push_back(a);
  if (resample_ == Resample::kDown) {
    downsample_ = register_module("downsample", Downsample(resample_channels));
  } else if (resample_ == Resample::kUp) {
    upsample_ = register_module("upsample", Upsample(resample_channels));
  }
}

torch::Tensor UnetLevelImpl::block_forward(size_t i, const torch::Tensor& x, const torch::Tensor& temb) {
  auto h = blocks_.at(i)->forward(x, temb);
  if (!attns_.empty()) h = attns_.at(i)->forward(h);
  return h;
}

torch::Tensor UnetLevelImpl::resample_forward(const torch::Tensor& x) {
  TORCH_CHECK(has_resample(), "UnetLevel: this level has no resampling");
  return resample_ == Resample::kDown ? downsample_->forward(x) : upsample_->forward(x);
}

UnetMidImpl::UnetMidImpl(int64_t channels, int64_t temb_channels, int64_t groups, double dropout) {
  block_1_ = register_module("block_1", ResnetBlock(channels, channels, temb_channels, groups, dropout));
  attn_1_ = register_module("attn_1", AttnBlock(channels, groups));
  block_2_ = register_module("block_2", ResnetBlock(channels, channels, temb_channels, groups, dropout));
}

torch::Tensor UnetMidImpl::forward(const torch::Tensor& x, const torch::Tensor& temb) {
  return block_2_->forward(attn_1_->forward(block_1_->forward(x, temb)), temb);
}

DiffusionUnetImpl::DiffusionUnetImpl(const diffusion::UnetOptions& options, int64_t in_channels, int64_t out_channels)
    : options_(options), levels_(0), in_channels_(in_channels) {
  validate(options, in_channels, out_channels);
  levels_ = static_cast<int64_t>(options.channel_mult.size());
  const int64_t ch = options.channels;
  const int64_t temb_ch = 4 * ch;
  const int64_t groups = options.groups;
  const double dropout = options.dropout;
  const auto& mult = options.channel_mult;
  // in_ch_mult = (1,) + ch_mult: the input width of each level.
  auto level_in_width = [&](int64_t level) { return level == 0 ? ch : ch * mult[level - 1]; };
  auto has_attention = [&](int64_t level) { return level == options.attention_level; };

  temb_ = register_module("temb", TimestepEmbedder(ch, temb_ch));
  conv_in_ = register_module("conv_in", conv3x3(in_channels, ch));

  down_ = register_module("down", torch::nn::ModuleList());
  int64_t block_in = ch;
  for (int64_t level = 0; level < levels_; ++level) {
    std::vector<ResnetBlock> blocks;
    std::vector<AttnBlock> attns;
    block_in = level_in_width(level);
    const int64_t block_out = ch * mult[level];
    for (int64_t i = 0; i < options.num_res_blocks; ++i) {
      blocks.emplace_back(block_in, block_out, temb_ch, groups, dropout);
      block_in = block_out;
      if (has_attention(level)) attns.emplace_back(block_in, groups);
    }
    const auto resample = level + 1 < levels_ ? UnetLevelImpl::Resample::kDown : UnetLevelImpl::Resample::kNone;
    down_->push_back(UnetLevel(std::move(blocks), std::move(attns), resample, block_in));
  }

  mid_ = register_module("mid", UnetMid(block_in, temb_ch, groups, dropout));

  // Built coarsest first (the channel chain runs from the mid block), registered finest first.
  std::vector<UnetLevel> up_levels(static_cast<size_t>(levels_), UnetLevel(nullptr));
  for (int64_t level = levels_ - 1; level >= 0; --level) {
    std::vector<ResnetBlock> blocks;
    std::vector<AttnBlock> attns;
    const int64_t block_out = ch * mult[level];
    for (int64_t i = 0; i <= options.num_res_blocks; ++i) {
      const int64_t skip_in = i == options.num_res_blocks ? level_in_width(level) : ch * mult[level];
      blocks.emplace_back(block_in + skip_in, block_out, temb_ch, groups, dropout);
      block_in = block_out;
      if (has_attention(level)) attns.emplace_back(block_in, groups);
    }
    const auto resample = level > 0 ? UnetLevelImpl::Resample::kUp : UnetLevelImpl::Resample::kNone;
    up_levels[static_cast<size_t>(level)] = UnetLevel(std::move(blocks), std::move(attns), resample, block_in);
  }
  up_ = register_module("up", torch::nn::ModuleList());
  for (const auto& level : up_levels) up_->push_back(level);

  norm_out_ = register_module("norm_out", group_norm(groups, block_in));
  conv_out_ = register_module("conv_out", conv3x3(block_in, out_channels));
}

torch::Tensor DiffusionUnetImpl::forward(const torch::Tensor& x, const torch::Tensor& t) {
  TORCH_CHECK(x.dim() == 4 && x.size(1) == in_channels_, "DiffusionUnet: input must be [B, ", in_channels_,
              ", H, W], got ", x.sizes());
  const int64_t multiple = size_multiple();
  TORCH_CHECK(x.size(2) % multiple == 0 && x.size(3) % multiple == 0, "DiffusionUnet: H and W must be multiples of ",
              multiple, " (2^(levels-1)) so the skip connections line up, got ", x.size(2), "x", x.size(3),
              "; pad or resize the input first");
  TORCH_CHECK(t.dim() == 1 && t.size(0) == x.size(0), "DiffusionUnet: timesteps must be [B] = [", x.size(0),
              "], got ", t.sizes());
  const auto temb = temb_->forward(t.to(x.options()));  // [B, 4*ch]

  std::vector<torch::Tensor> skips{conv_in_->forward(x)};
  for (int64_t level = 0; level < levels_; ++level) {
    auto down = down_[level]->as<UnetLevelImpl>();
    for (size_t i = 0; i < down->num_blocks(); ++i) skips.push_back(down->block_forward(i, skips.back(), temb));
    if (down->has_resample()) skips.push_back(down->resample_forward(skips.back()));
  }

  auto h = mid_->forward(skips.back(), temb);

  for (int64_t level = levels_ - 1; level >= 0; --level) {
    auto up = up_[level]->as<UnetLevelImpl>();
    for (size_t i = 0; i < up->num_blocks(); ++i) {
      h = up->block_forward(i, torch::cat({h, skips.back()}, 1), temb);
      skips.pop_back();
    }
    if (up->has_resample()) h = up->resample_forward(h);
  }
  return conv_out_->forward(swish(forward_in_weight_dtype(norm_out_, h)));
}

}  // namespace endoddc::diffusion
