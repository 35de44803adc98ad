#include "endoddc/model/model_options_io.h"

#include <yaml-cpp/yaml.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

namespace endoddc::model {
namespace {

using Json = nlohmann::ordered_json;

// Walks a YAML mapping, applying known keys and rejecting unknown ones.
class Reader {
 public:
  Reader(const YAML::Node& node, std::string path, const std::string& source)
      : node_(node), present_(node.IsDefined() && !node.IsNull()), path_(std::move(path)), source_(source) {
    if (present_ && !node_.IsMap()) fail("", "must be a mapping");
  }
  ~Reader() noexcept(false) {
    if (std::uncaught_exceptions() > 0 || !present_) return;
    for (const auto& item : node_) {
      const auto key = item.first.as<std::string>();
      if (!seen_.count(key)) fail(key, "is not a known option");
    }
  }

  template <typename T>
  void get(const char* key, T& value) {
    const YAML::Node child = lookup(key);
    if (!child.IsDefined() || child.IsNull()) return;
    try {
      value = child.as<T>();
    } catch (const YAML::Exception&) {
      fail(key, "has the wrong type");
    }
  }
  template <typename T, std::size_t N>
  void get(const char* key, std::array<T, N>& value) {
    std::vector<T> list(value.begin(), value.end());
    get(key, list);
    if (list.size() != N) fail(key, "must have " + std::to_string(N) + " entries");
    std::copy(list.begin(), list.end(), value.begin());
  }
  template <typename E>
  void get_enum(const char* key, E& value, E (*parse)(const std::string&)) {
    std::string text = to_string(value);
    get(key, text);
    try {
      value = parse(text);
    } catch (const std::invalid_argument& e) {
      fail(key, std::string("has an invalid value: ") + e.what());
    }
  }
  Reader child(const char* key) { return Reader(lookup(key), path_ + key + ".", source_); }

  [[noreturn]] void fail(const std::string& key, const std::string& what) const {
    throw ConfigError(source_ + ": model option '" + path_ + key + "' " + what);
  }

 private:
  // Read-only lookup: a missing key must not create a node.
  YAML::Node lookup(const char* key) {
    seen_.insert(key);
    if (!present_) return YAML::Node(YAML::NodeType::Undefined);
    const YAML::Node& node = node_;
    return node[key];
  }

  YAML::Node node_;
  bool present_;
  std::string path_;
  const std::string& source_;
  std::set<std::string> seen_;
};

void read_all(Reader& r, ModelOptions& o) {
  r.get("preset", o.preset);
  r.get_enum("depth_format", o.depth_format, parse_depth_format);
  r.get("gru_iters", o.gru_iters);
  r.get("hidden_dim", o.hidden_dim);
  r.get("context_dim", o.context_dim);
  r.get("grad_clamp", o.grad_clamp);
  r.get("use_diffusion", o.use_diffusion);
  r.get("seed", o.seed);
  {
    auto b = r.child("backbone");
    auto& ob = o.backbone;
    b.get("stem_rgb_channels", ob.stem_rgb_channels);
    b.get("stem_depth_channels", ob.stem_depth_channels);
    b.get("stem_channels", ob.stem_channels);
    {
      auto rn = b.child("resnet");
      rn.get("layer1_blocks", ob.resnet.layer1_blocks);
      rn.get("layer2_channels", ob.resnet.layer2_channels);
      rn.get("layer2_blocks", ob.resnet.layer2_blocks);
    }
    {
      auto p = b.child("pvt");
      p.get("embed_dims", ob.pvt.embed_dims);
      p.get("depths", ob.pvt.depths);
      p.get("num_heads", ob.pvt.num_heads);
      p.get("mlp_ratios", ob.pvt.mlp_ratios);
      p.get("sr_ratios", ob.pvt.sr_ratios);
      p.get("pos_embed_grid", ob.pvt.pos_embed_grid);
      p.get("last_stage_has_cls_slot", ob.pvt.last_stage_has_cls_slot);
      p.get("cbam_ratio", ob.pvt.cbam_ratio);
      p.get("drop_path_rate", ob.pvt.drop_path_rate);
    }
    b.get("decoder_channels", ob.decoder_channels);
    b.get("decoder_cbam_ratios", ob.decoder_cbam_ratios);
    b.get("guide_head_channels", ob.guide_head_channels);
    b.get("conf_head_channels", ob.conf_head_channels);
    b.get("depth_head_channels", ob.depth_head_channels);
    b.get("context_head_channels", ob.context_head_channels);
  }
  {
    auto u = r.child("update");
    u.get("encoder_channels", o.update.encoder_channels);
    u.get("grad_encoder_channels", o.update.grad_encoder_channels);
    u.get("head_channels", o.update.head_channels);
    u.get("mask_channels", o.update.mask_channels);
  }
  {
    auto d = r.child("diffusion");
    auto& od = o.diffusion;
    d.get("train_timesteps", od.train_timesteps);
    d.get("beta_start", od.beta_start);
    d.get("beta_end", od.beta_end);
    d.get("sampling_steps", od.sampling_steps);
    d.get("eta", od.eta);
    d.get_enum("init", od.init, parse_diffusion_init);
    d.get_enum("grid", od.grid, parse_diffusion_grid);
    d.get_enum("condition", od.condition, parse_diffusion_condition);
    d.get_enum("quantile_scope", od.quantile_scope, parse_quantile_scope);
    d.get("quantile_low", od.quantile_low);
    d.get("quantile_high", od.quantile_high);
    d.get("official_grid_height", od.official_grid_height);
    d.get("official_grid_width", od.official_grid_width);
    auto u = d.child("unet");
    u.get("channels", od.unet.channels);
    u.get("channel_mult", od.unet.channel_mult);
    u.get("num_res_blocks", od.unet.num_res_blocks);
    u.get("attention_level", od.unet.attention_level);
    u.get("groups", od.unet.groups);
    u.get("dropout", od.unet.dropout);
  }
  {
    auto s = r.child("spn");
    s.get("iterations", o.spn.iterations);
    s.get("neighbors", o.spn.neighbors);
  }
}

}  // namespace

ModelOptions model_options_from_string(const std::string& document, const std::string& source) {
  YAML::Node root;
  try {
    root = YAML::Load(document);
  } catch (const YAML::Exception& e) {
    throw ConfigError(source + ": not a valid YAML/JSON document: " + e.what());
  }
  if (root && !root.IsNull() && !root.IsMap()) throw ConfigError(source + ": model options must be a mapping");
  ModelOptions options;
  if (root && root.IsMap() && root["preset"]) {
    try {
      options = preset(root["preset"].as<std::string>());
    } catch (const std::exception& e) {
      throw ConfigError(source + ": " + e.what());
    }
  }
  {
    Reader reader(root, "", source);
    read_all(reader, options);
  }
  try {
    options.validate();
  } catch (const std::invalid_argument& e) {
    throw ConfigError(source + ": " + e.what());
  }
  return options;
}

ModelOptions load_model_options(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw ConfigError("cannot open model options file '" + path + "'");
  std::stringstream text;
  text << in.rdbuf();
  return model_options_from_string(text.str(), path);
}

ModelOptions resolve_model_options(const std::string& preset_or_path) {
  const auto names = preset_names();
  if (std::find(names.begin(), names.end(), preset_or_path) != names.end()) return preset(preset_or_path);
  if (std::filesystem::exists(preset_or_path)) return load_model_options(preset_or_path);
  throw ConfigError("'" + preset_or_path + "' is neither a model preset (paper, small, tiny) nor a file");
}

std::string model_options_to_json(const ModelOptions& o) {
  const auto& b = o.backbone;
  const auto& d = o.diffusion;
  Json j;
  j["preset"] = o.preset;
  j["depth_format"] = to_string(o.depth_format);
  j["gru_iters"] = o.gru_iters;
  j["hidden_dim"] = o.hidden_dim;
  j["context_dim"] = o.context_dim;
  j["grad_clamp"] = o.grad_clamp;
  j["use_diffusion"] = o.use_diffusion;
  j["seed"] = o.seed;
  j["backbone"] = {
      {"stem_rgb_channels", b.stem_rgb_channels},
      {"stem_depth_channels", b.stem_depth_channels},
      {"stem_channels", b.stem_channels},
      {"resnet",
       {{"layer1_blocks", b.resnet.layer1_blocks},
        {"layer2_channels", b.resnet.layer2_channels},
        {"layer2_blocks", b.resnet.layer2_blocks}}},
      {"pvt",
       {{"embed_dims", b.pvt.embed_dims},
        {"depths", b.pvt.depths},
        {"num_heads", b.pvt.num_heads},
        {"mlp_ratios", b.pvt.mlp_ratios},
        {"sr_ratios", b.pvt.sr_ratios},
        {"pos_embed_grid", b.pvt.pos_embed_grid},
        {"last_stage_has_cls_slot", b.pvt.last_stage_has_cls_slot},
        {"cbam_ratio", b.pvt.cbam_ratio},
        {"drop_path_rate", b.pvt.drop_path_rate}}},
      {"decoder_channels", b.decoder_channels},
      {"decoder_cbam_ratios", b.decoder_cbam_ratios},
      {"guide_head_channels", b.guide_head_channels},
      {"conf_head_channels", b.conf_head_channels},
      {"depth_head_channels", b.depth_head_channels},
      {"context_head_channels", b.context_head_channels}};
  j["update"] = {{"encoder_channels", o.update.encoder_channels},
                 {"grad_encoder_channels", o.update.grad_encoder_channels},
                 {"head_channels", o.update.head_channels},
                 {"mask_channels", o.update.mask_channels}};
  j["diffusion"] = {{"train_timesteps", d.train_timesteps},
                    {"beta_start", d.beta_start},
                    {"beta_end", d.beta_end},
                    {"sampling_steps", d.sampling_steps},
                    {"eta", d.eta},
                    {"init", to_string(d.init)},
                    {"grid", to_string(d.grid)},
                    {"condition", to_string(d.condition)},
                    {"quantile_scope", to_string(d.quantile_scope)},
                    {"quantile_low", d.quantile_low},
                    {"quantile_high", d.quantile_high},
                    {"official_grid_height", d.official_grid_height},
                    {"official_grid_width", d.official_grid_width},
                    {"unet",
                     {{"channels", d.unet.channels},
                      {"channel_mult", d.unet.channel_mult},
                      {"num_res_blocks", d.unet.num_res_blocks},
                      {"attention_level", d.unet.attention_level},
                      {"groups", d.unet.groups},
                      {"dropout", d.unet.dropout}}}};
  j["spn"] = {{"iterations", o.spn.iterations}, {"neighbors", o.spn.neighbors}};
  return j.dump();
}

}  // namespace endoddc::model
