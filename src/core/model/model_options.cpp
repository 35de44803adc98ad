#include "endoddc/model/model_options.h"

#include "endoddc/model/input_rules.h"

#include <stdexcept>

namespace endoddc::model {
namespace {

void require(bool ok, const std::string& what) {
  if (!ok) throw std::invalid_argument("ModelOptions: " + what);
}

ModelOptions small_preset() {
  ModelOptions o;
  o.preset = "small";
  o.hidden_dim = 32;
  o.context_dim = 32;
  auto& b = o.backbone;
  b.stem_rgb_channels = 24;
  b.stem_depth_channels = 8;
  b.stem_channels = 32;
  b.resnet = {2, 64, 2};
  b.pvt.embed_dims = {32, 64, 160, 256};
  b.pvt.depths = {2, 2, 2, 2};
  b.pvt.num_heads = {1, 2, 5, 8};
  b.pvt.mlp_ratios = {4, 4, 4, 4};
  b.pvt.pos_embed_grid = {56, 28, 14, 7};
  b.decoder_channels = {128, 64, 32, 32, 32};
  b.decoder_cbam_ratios = {8, 4, 2, 2, 2};
  b.guide_head_channels = 32;
  b.conf_head_channels = 16;
  b.depth_head_channels = 32;
  b.context_head_channels = 32;
  o.update = {32, 16, 64, 128};
  o.diffusion.unet.channels = 32;
  o.diffusion.unet.channel_mult = {1, 1, 2, 2};
  o.diffusion.sampling_steps = 10;
  return o;
}

ModelOptions tiny_preset() {
  ModelOptions o;
  o.preset = "tiny";
  o.gru_iters = 2;
  o.hidden_dim = 16;
  o.context_dim = 16;
  auto& b = o.backbone;
  b.stem_rgb_channels = 8;
  b.stem_depth_channels = 8;
  b.stem_channels = 16;
  b.resnet = {1, 16, 1};
  b.pvt.embed_dims = {16, 32, 32, 64};
  b.pvt.depths = {1, 1, 1, 1};
  b.pvt.num_heads = {1, 1, 2, 2};
  b.pvt.mlp_ratios = {2, 2, 2, 2};
  b.pvt.pos_embed_grid = {28, 14, 7, 4};
  b.pvt.cbam_ratio = 8;
  b.decoder_channels = {32, 16, 16, 16, 16};
  b.decoder_cbam_ratios = {4, 2, 2, 2, 2};
  b.guide_head_channels = 16;
  b.conf_head_channels = 8;
  b.depth_head_channels = 16;
  b.context_head_channels = 16;
  o.update = {16, 8, 16, 32};
  o.diffusion.unet.channels = 16;
  o.diffusion.unet.channel_mult = {1, 2, 2};
  o.diffusion.unet.num_res_blocks = 1;
  o.diffusion.unet.groups = 8;
  o.diffusion.sampling_steps = 4;
  o.spn.iterations = 3;
  return o;
}

}  // namespace

std::vector<std::string> preset_names() { return {"paper", "small", "tiny"}; }

ModelOptions preset(const std::string& name) {
  if (name == "paper") return ModelOptions{};
  if (name == "small") return small_preset();
  if (name == "tiny") return tiny_preset();
  throw std::invalid_argument("unknown model preset '" + name + "' (known: paper, small, tiny)");
}

void ModelOptions::validate() const {
  require(gru_iters >= 1, "gru_iters must be >= 1");
  require(hidden_dim > 0 && context_dim > 0, "hidden_dim and context_dim must be positive");
  require(grad_clamp > 0, "grad_clamp must be positive");
  const auto& b = backbone;
  require(b.stem_rgb_channels > 0 && b.stem_depth_channels > 0 && b.stem_channels > 0,
          "stem channels must be positive");
  require(b.resnet.layer1_blocks >= 1 && b.resnet.layer2_blocks >= 1 && b.resnet.layer2_channels > 0,
          "resnet head needs at least one block per layer");
  for (int i = 0; i < 4; ++i) {
    const auto s = std::to_string(i + 1);
    require(b.pvt.embed_dims[i] > 0 && b.pvt.depths[i] >= 1, "pvt stage " + s + " is empty");
    require(b.pvt.num_heads[i] >= 1 && b.pvt.embed_dims[i] % b.pvt.num_heads[i] == 0,
            "pvt stage " + s + ": embed_dim must be divisible by num_heads");
    require(b.pvt.mlp_ratios[i] >= 1 && b.pvt.sr_ratios[i] >= 1 && b.pvt.pos_embed_grid[i] >= 1,
            "pvt stage " + s + ": mlp_ratio, sr_ratio and pos_embed_grid must be >= 1");
    require(b.pvt.embed_dims[i] / b.pvt.cbam_ratio >= 1,
            "pvt stage " + s + ": embed_dim / cbam_ratio must be >= 1");
  }
  require(b.pvt.drop_path_rate >= 0 && b.pvt.drop_path_rate < 1, "drop_path_rate must be in [0, 1)");
  for (int i = 0; i < 5; ++i) {
    require(b.decoder_channels[i] > 0 && b.decoder_cbam_ratios[i] >= 1 &&
                b.decoder_channels[i] / b.decoder_cbam_ratios[i] >= 1,
            "decoder block " + std::to_string(6 - i) + ": channels / cbam ratio must be >= 1");
  }
  require(b.guide_head_channels > 0 && b.conf_head_channels > 0 && b.depth_head_channels > 0 &&
              b.context_head_channels > 0,
          "head widths must be positive");
  require(update.encoder_channels > 0 && update.grad_encoder_channels > 0 && update.head_channels > 0 &&
              update.mask_channels > 0,
          "update block widths must be positive");
  // The encoders emit hidden_dim channels including the raw depth (and gradient) channels.
  require(hidden_dim > 3, "hidden_dim must exceed 3 (the encoders append depth and gradients)");
  try {
    diffusion.validate();
  } catch (const std::invalid_argument& e) {
    require(false, e.what());
  }
  require(input_height >= kMinInputSide && input_width >= kMinInputSide &&
              input_height % kInputMultiple == 0 && input_width % kInputMultiple == 0,
          "input_height and input_width must be multiples of " + std::to_string(kInputMultiple) + " and at least " +
              std::to_string(kMinInputSide));
  require(spn.iterations >= 1, "spn.iterations must be >= 1");
  require(spn.neighbors == 5, "spn.neighbors must be 5 (the fixed cross of DySPN)");
}

const char* to_string(DepthFormat v) { return v == DepthFormat::kLinear ? "linear" : "exp"; }

const char* to_string(PrefillSource v) {
  switch (v) {
    case PrefillSource::kNearest: return "nearest";
    case PrefillSource::kIpBasic: return "ip_basic";
    case PrefillSource::kLinear: return "linear";
    case PrefillSource::kNone: break;
  }
  return "none";
}

PrefillSource parse_prefill_source(const std::string& s) {
  for (auto v : {PrefillSource::kNone, PrefillSource::kNearest, PrefillSource::kIpBasic, PrefillSource::kLinear})
    if (s == to_string(v)) return v;
  throw std::invalid_argument("ModelOptions: prefill '" + s + "' is not one of none, nearest, ip_basic, linear");
}

DepthFormat parse_depth_format(const std::string& s) {
  if (s == "linear") return DepthFormat::kLinear;
  if (s == "exp") return DepthFormat::kExp;
  throw std::invalid_argument("ModelOptions: depth_format '" + s + "' is not one of linear, exp");
}

}  // namespace endoddc::model
