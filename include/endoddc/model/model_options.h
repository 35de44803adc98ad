// Architecture and behaviour options of the EndoDDC network.
//
// One struct tree describes every size of the model; presets fill it. The `paper` preset equals the
// reference model parameter for parameter (see NETWORK.md §13-14); the smaller presets keep the same
// topology with narrower layers so the CPU and the tests can run it.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "endoddc/diffusion/diffusion_options.h"

namespace endoddc::model {

/// How the network represents depth between the GRU and the output (NETWORK.md §8).
enum class DepthFormat { kLinear, kExp };
/// ResNet-style convolutional head of the hybrid encoder (torchvision resnet34 layer1/layer2).
struct ResnetHeadOptions {
  int64_t layer1_blocks = 3;      ///< BasicBlocks at full resolution
  int64_t layer2_channels = 128;  ///< channels of layer2 (stride 2)
  int64_t layer2_blocks = 4;
};

/// The four PVT stages (PVT-v1-Small shaped in the paper preset).
struct PvtOptions {
  std::array<int64_t, 4> embed_dims{64, 128, 320, 512};
  std::array<int64_t, 4> depths{3, 4, 6, 3};
  std::array<int64_t, 4> num_heads{1, 2, 5, 8};
  std::array<int64_t, 4> mlp_ratios{8, 8, 4, 4};
  std::array<int64_t, 4> sr_ratios{8, 4, 2, 1};
  /// Side of the stored positional-embedding grid of each stage (img_size 224 / patch strides).
  std::array<int64_t, 4> pos_embed_grid{112, 28, 14, 7};
  /// Stage 4's stored embedding carries one extra leading (class-token) slot that is dropped.
  bool last_stage_has_cls_slot = true;
  int64_t cbam_ratio = 16;  ///< CBAM reduction inside each block's CNN branch
  double drop_path_rate = 0.1;
};

/// Backbone: rgbd stem, hybrid encoder, CBAM decoder and heads (NETWORK.md §3).
struct BackboneOptions {
  int64_t stem_rgb_channels = 48;
  int64_t stem_depth_channels = 16;
  int64_t stem_channels = 64;  ///< fe1 and layer1 width
  ResnetHeadOptions resnet;
  PvtOptions pvt;
  /// Output widths of dec6, dec5, dec4, dec3, dec2.
  std::array<int64_t, 5> decoder_channels{256, 128, 64, 64, 64};
  /// CBAM reduction ratios of dec6..dec2.
  std::array<int64_t, 5> decoder_cbam_ratios{16, 8, 4, 4, 4};
  int64_t guide_head_channels = 64;   ///< gd_dec1 width
  int64_t conf_head_channels = 32;    ///< cf_dec1 width
  int64_t depth_head_channels = 64;   ///< dep_dec1 width
  int64_t context_head_channels = 64; ///< ctx_dec1 width
};

/// Both ConvGRU update blocks (NETWORK.md §4).
struct UpdateBlockOptions {
  int64_t encoder_channels = 64;       ///< first conv of each depth/gradient encoder path
  int64_t grad_encoder_channels = 32;  ///< second conv of the gradient block's two paths
  int64_t head_channels = 128;         ///< depth / gradient head hidden width
  int64_t mask_channels = 256;         ///< convex-mask head hidden width
};

/// DySPN refinement (`prop_layer`, NETWORK.md §7).
struct SpnOptions {
  int64_t iterations = 6;
  int64_t neighbors = 5;
};

/// A classical fill of the sparse depth that the backbone's depth stem sees instead of the sparse
/// map (model/prefill.h). Not part of the authors' network: every preset leaves it off. DySPN
/// still anchors on the measured samples themselves.
enum class PrefillSource { kNone, kNearest, kIpBasic, kLinear };

/// The whole model. Defaults are the `paper` preset with the product's behaviour switches.
struct ModelOptions {
  std::string preset = "paper";
  DepthFormat depth_format = DepthFormat::kLinear;
  int64_t gru_iters = 5;
  int64_t hidden_dim = 64;   ///< GRU hidden state width
  int64_t context_dim = 64;  ///< GRU input (context) width
  double grad_clamp = 1.0;   ///< |G| bound of the gradient GRU
  bool use_diffusion = true;
  uint64_t seed = 43;        ///< seeds the diffusion noise at inference
  PrefillSource prefill = PrefillSource::kNone;
  /// The input size the model is trained at: the pipeline's default network size.
  int64_t input_height = 256;
  int64_t input_width = 320;
  BackboneOptions backbone;
  UpdateBlockOptions update;
  diffusion::DiffusionOptions diffusion;
  SpnOptions spn;

  /// Throws std::invalid_argument naming the first inconsistent field.
  void validate() const;
};

/// Names of the built-in presets: "paper", "small", "tiny".
std::vector<std::string> preset_names();
/// A built-in preset; throws std::invalid_argument for an unknown name.
ModelOptions preset(const std::string& name);

const char* to_string(DepthFormat v);
/// Parses the lower-case names printed by to_string; throws std::invalid_argument otherwise.
DepthFormat parse_depth_format(const std::string& s);
const char* to_string(PrefillSource v);  ///< "none", "nearest", "ip_basic", "linear"
/// Parses the names printed by to_string; throws std::invalid_argument otherwise.
PrefillSource parse_prefill_source(const std::string& s);

}  // namespace endoddc::model
