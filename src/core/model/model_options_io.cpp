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

// Writes every field into a JSON object; the same visit() drives reading and writing, so the two
// can never list different fields.
class Writer {
 public:
  explicit Writer(Json& json) : json_(json) {}
  template <typename T>
  void get(const char* key, T& value) {
    json_[key] = value;
  }
  template <typename E>
  void get_enum(const char* key, E& value, E (*)(const std::string&)) {
    json_[key] = to_string(value);
  }
  Writer child(const char* key) { return Writer(json_[key]); }

 private:
  Json& json_;
};

// Every field of ModelOptions, once. V is Reader or Writer.
template <typename V>
void visit(V& v, ModelOptions& o) {
  v.get("preset", o.preset);
  v.get_enum("depth_format", o.depth_format, parse_depth_format);
  v.get("gru_iters", o.gru_iters);
  v.get("hidden_dim", o.hidden_dim);
  v.get("context_dim", o.context_dim);
  v.get("grad_clamp", o.grad_clamp);
  v.get("use_diffusion", o.use_diffusion);
  v.get("seed", o.seed);
  {
    auto b = v.child("backbone");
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
    auto u = v.child("update");
    u.get("encoder_channels", o.update.encoder_channels);
    u.get("grad_encoder_channels", o.update.grad_encoder_channels);
    u.get("head_channels", o.update.head_channels);
    u.get("mask_channels", o.update.mask_channels);
  }
  {
    auto d = v.child("diffusion");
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
    auto sp = v.child("spn");
    sp.get("iterations", o.spn.iterations);
    sp.get("neighbors", o.spn.neighbors);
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
    visit(reader, options);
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

std::string model_options_to_json(const ModelOptions& options) {
  Json json = Json::object();
  Writer writer(json);
  ModelOptions copy = options;
  visit(writer, copy);
  return json.dump();
}

}  // namespace endoddc::model
