#include "endoddc/model/model_options_io.h"

#include <algorithm>
#include <filesystem>

#include "endoddc/io/options_document.h"

namespace endoddc::model {

// Every field of ModelOptions, once (io/options_document.h). V is OptionsReader or OptionsWriter;
// found by io::read_options / write_options through argument-dependent lookup.
template <typename V>
void visit(V& v, ModelOptions& o) {
  v.field("preset", o.preset);
  v.enum_field("depth_format", o.depth_format, parse_depth_format);
  v.field("gru_iters", o.gru_iters);
  v.field("hidden_dim", o.hidden_dim);
  v.field("context_dim", o.context_dim);
  v.field("grad_clamp", o.grad_clamp);
  v.field("use_diffusion", o.use_diffusion);
  v.field("seed", o.seed);
  v.enum_field("prefill", o.prefill, parse_prefill_source);
  v.field("input_height", o.input_height);
  v.field("input_width", o.input_width);
  {
    auto b = v.child("backbone");
    auto& ob = o.backbone;
    b.field("stem_rgb_channels", ob.stem_rgb_channels);
    b.field("stem_depth_channels", ob.stem_depth_channels);
    b.field("stem_channels", ob.stem_channels);
    {
      auto rn = b.child("resnet");
      rn.field("layer1_blocks", ob.resnet.layer1_blocks);
      rn.field("layer2_channels", ob.resnet.layer2_channels);
      rn.field("layer2_blocks", ob.resnet.layer2_blocks);
    }
    {
      auto p = b.child("pvt");
      p.field("embed_dims", ob.pvt.embed_dims);
      p.field("depths", ob.pvt.depths);
      p.field("num_heads", ob.pvt.num_heads);
      p.field("mlp_ratios", ob.pvt.mlp_ratios);
      p.field("sr_ratios", ob.pvt.sr_ratios);
      p.field("pos_embed_grid", ob.pvt.pos_embed_grid);
      p.field("last_stage_has_cls_slot", ob.pvt.last_stage_has_cls_slot);
      p.field("cbam_ratio", ob.pvt.cbam_ratio);
      p.field("drop_path_rate", ob.pvt.drop_path_rate);
    }
    b.field("decoder_channels", ob.decoder_channels);
    b.field("decoder_cbam_ratios", ob.decoder_cbam_ratios);
    b.field("guide_head_channels", ob.guide_head_channels);
    b.field("conf_head_channels", ob.conf_head_channels);
    b.field("depth_head_channels", ob.depth_head_channels);
    b.field("context_head_channels", ob.context_head_channels);
  }
  {
    auto u = v.child("update");
    u.field("encoder_channels", o.update.encoder_channels);
    u.field("grad_encoder_channels", o.update.grad_encoder_channels);
    u.field("head_channels", o.update.head_channels);
    u.field("mask_channels", o.update.mask_channels);
  }
  visit_child(v, "diffusion", o.diffusion);
  {
    auto sp = v.child("spn");
    sp.field("iterations", o.spn.iterations);
    sp.field("neighbors", o.spn.neighbors);
  }
}

ModelOptions model_options_from_string(const std::string& document, const std::string& source) {
  const YAML::Node root = io::parse_options_document(document, source);
  ModelOptions options;
  if (root && root.IsMap() && root["preset"]) {
    try {
      options = preset(root["preset"].as<std::string>());
    } catch (const std::exception& e) {
      throw ConfigError(source + ": " + e.what());
    }
  }
  io::read_options(root, source, "model option", options);
  try {
    options.validate();
  } catch (const std::invalid_argument& e) {
    throw ConfigError(source + ": " + e.what());
  }
  return options;
}

ModelOptions load_model_options(const std::string& path) {
  return model_options_from_string(io::read_options_file(path), path);
}

ModelOptions resolve_model_options(const std::string& preset_or_path) {
  const auto names = preset_names();
  if (std::find(names.begin(), names.end(), preset_or_path) != names.end()) return preset(preset_or_path);
  if (std::filesystem::exists(preset_or_path)) return load_model_options(preset_or_path);
  throw ConfigError("'" + preset_or_path + "' is neither a model preset (paper, small, tiny) nor a file");
}

std::string model_options_to_json(const ModelOptions& options) { return io::write_options(options).dump(); }

}  // namespace endoddc::model
