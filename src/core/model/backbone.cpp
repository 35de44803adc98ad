#include "endoddc/model/backbone.h"

#include "endoddc/model/cbam.h"
#include "endoddc/model/conv_blocks.h"
#include "endoddc/model/input_rules.h"

namespace endoddc::model {

namespace nn = torch::nn;

namespace {
// Transposed conv (x2) followed by a CBAM block: one decoder stage.
nn::Sequential decoder_stage(int64_t in_channels, int64_t out_channels, int64_t cbam_ratio) {
  return nn::Sequential(convt_bn_relu(in_channels, out_channels), CbamBlock(out_channels, cbam_ratio));
}
}  // namespace

BackboneImpl::BackboneImpl(const ModelOptions& options) {
  const auto& b = options.backbone;
  const auto& e = b.pvt.embed_dims;
  const auto& d = b.decoder_channels;
  const auto& r = b.decoder_cbam_ratios;
  const int64_t fe1 = b.stem_channels, fe2 = b.stem_channels, fe3 = b.resnet.layer2_channels;

  conv1_rgb_ = register_module("conv1_rgb", conv_bn_relu(3, b.stem_rgb_channels, 3, 1, 1, false));
  conv1_dep_ = register_module("conv1_dep", conv_bn_relu(1, b.stem_depth_channels, 3, 1, 1, false));
  conv1_ = register_module("conv1",
                           conv_bn_relu(b.stem_rgb_channels + b.stem_depth_channels, fe1, 3, 1, 1, false));
  former_ = register_module("former", PvtEncoder(b));

  dec6_ = register_module("dec6", decoder_stage(e[3], d[0], r[0]));
  dec5_ = register_module("dec5", decoder_stage(d[0] + e[2], d[1], r[1]));
  dec4_ = register_module("dec4", decoder_stage(d[1] + e[1], d[2], r[2]));
  dec3_ = register_module("dec3", decoder_stage(d[2] + e[0], d[3], r[3]));
  dec2_ = register_module("dec2", decoder_stage(d[3] + fe3, d[4], r[4]));

  const int64_t guide_channels = options.spn.iterations * options.spn.neighbors;
  gd_dec1_ = register_module("gd_dec1", conv_bn_relu(d[4] + fe2, b.guide_head_channels, 3, 1, 1));
  gd_dec0_ = register_module("gd_dec0",
                             conv_bn_relu(b.guide_head_channels + fe1, guide_channels, 3, 1, 1, false, false));
  cf_dec1_ = register_module("cf_dec1", conv_bn_relu(d[4] + fe2, b.conf_head_channels, 3, 1, 1));
  cf_dec0_ = register_module("cf_dec0",
                             nn::Conv2d(nn::Conv2dOptions(b.conf_head_channels + fe1, 1, 3).padding(1)));
  const int64_t decoder_feature = d[2] + e[0];
  dep_dec1_ = register_module("dep_dec1", conv_bn_relu(decoder_feature, b.depth_head_channels, 3, 1, 1));
  dep_dec0_ = register_module("dep_dec0", conv_bn_relu(b.depth_head_channels, 1, 3, 1, 1, false, true));
  ctx_dec1_ = register_module("ctx_dec1", conv_bn_relu(decoder_feature, b.context_head_channels, 3, 1, 1));
  // The reference sizes this head hidden + hidden; hidden + context is what the GRUs split.
  ctx_dec0_ = register_module("ctx_dec0", conv_bn_relu(b.context_head_channels,
                                                       options.hidden_dim + options.context_dim, 3, 1, 1,
                                                       false, false));
}

BackboneOutput BackboneImpl::forward(const torch::Tensor& rgb, const torch::Tensor& sparse_depth_mm) {
  check_network_inputs(rgb, sparse_depth_mm, conv1_rgb_->parameters().front(), "Backbone");
  const auto fe1 = conv1_->forward(
      torch::cat({conv1_rgb_->forward(rgb), conv1_dep_->forward(sparse_depth_mm)}, 1));  // [B,C,H,W]
  const auto f = former_->forward(fe1);

  const auto fd6 = dec6_->forward(f.fe7);
  const auto fd5 = dec5_->forward(concat_resized(fd6, f.fe6));
  const auto fd4 = dec4_->forward(concat_resized(fd5, f.fe5));
  const auto decoder_feature = concat_resized(fd4, f.fe4);  // [B,d4+E1,H/4,W/4]
  const auto fd3 = dec3_->forward(decoder_feature);
  const auto fd2 = dec2_->forward(concat_resized(fd3, f.fe3));
  const auto full_res = concat_resized(fd2, f.fe2);  // [B,d2+C,H,W]

  BackboneOutput out;
  out.spn_guide = gd_dec0_->forward(concat_resized(gd_dec1_->forward(full_res), fe1));
  out.spn_conf = cf_dec0_->forward(concat_resized(cf_dec1_->forward(full_res), fe1));
  out.init_depth = dep_dec0_->forward(dep_dec1_->forward(decoder_feature));
  out.context = ctx_dec0_->forward(ctx_dec1_->forward(decoder_feature));
  return out;
}

}  // namespace endoddc::model
