// Presets, YAML files and the JSON kept in weight files.
#include <gtest/gtest.h>

#include <filesystem>

#include "endoddc/model/model_options_io.h"
#include "support/shared_paths.h"

namespace endoddc::model {
namespace {

TEST(ModelOptions, EveryPresetValidates) {
  for (const auto& name : preset_names()) {
    EXPECT_NO_THROW(preset(name).validate()) << name;
    // The presets are the authors' network: no pre-fill.
    EXPECT_EQ(preset(name).prefill, PrefillSource::kNone) << name;
  }
  EXPECT_THROW(preset("huge"), std::invalid_argument);
}

TEST(ModelOptions, EveryShippedYamlParsesAndValidates) {
  std::size_t files = 0;
  for (const auto& entry : std::filesystem::directory_iterator(test::source_dir() + "/config/model")) {
    if (entry.path().extension() != ".yaml") continue;
    EXPECT_NO_THROW(load_model_options(entry.path().string())) << entry.path();
    ++files;
  }
  EXPECT_GE(files, 3u);
}

TEST(ModelOptions, YamlOverridesThePreset) {
  const auto o = model_options_from_string(
      "preset: small\ngru_iters: 3\ndiffusion:\n  grid: official\n  init: noise\n  sampling_steps: 5\n");
  EXPECT_EQ(o.preset, "small");
  EXPECT_EQ(o.hidden_dim, preset("small").hidden_dim);
  EXPECT_EQ(o.gru_iters, 3);
  EXPECT_EQ(o.diffusion.grid, diffusion::DiffusionGrid::kOfficial);
  EXPECT_EQ(o.diffusion.init, diffusion::DiffusionInit::kNoise);
  EXPECT_EQ(o.diffusion.sampling_steps, 5);
}

TEST(ModelOptions, JsonRoundTripKeepsEveryField) {
  auto o = preset("tiny");
  o.depth_format = DepthFormat::kExp;
  o.diffusion.quantile_scope = diffusion::QuantileScope::kBatch;
  o.diffusion.condition = diffusion::DiffusionCondition::kNone;
  o.backbone.pvt.embed_dims = {16, 32, 48, 64};
  o.seed = 99;
  o.prefill = PrefillSource::kIpBasic;
  const auto json = model_options_to_json(o);
  const auto back = model_options_from_string(json, "round trip");
  EXPECT_EQ(model_options_to_json(back), json);
  EXPECT_EQ(back.depth_format, DepthFormat::kExp);
  EXPECT_EQ(back.diffusion.quantile_scope, diffusion::QuantileScope::kBatch);
  EXPECT_EQ(back.diffusion.condition, diffusion::DiffusionCondition::kNone);
  EXPECT_EQ(back.backbone.pvt.embed_dims, (std::array<int64_t, 4>{16, 32, 48, 64}));
  EXPECT_EQ(back.diffusion.unet.channel_mult, o.diffusion.unet.channel_mult);
  EXPECT_EQ(back.seed, 99u);
  EXPECT_EQ(back.prefill, PrefillSource::kIpBasic);
  EXPECT_NE(json.find("\"official_grid_width\""), std::string::npos);
}

TEST(ModelOptions, BadDocumentsGiveClearErrors) {
  auto message_of = [](const std::string& doc) {
    try {
      model_options_from_string(doc, "test.yaml");
    } catch (const ConfigError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message_of("gru_itres: 3").find("gru_itres"), std::string::npos);
  EXPECT_NE(message_of("diffusion:\n  grid: square").find("diffusion.grid"), std::string::npos);
  EXPECT_NE(message_of("prefill: bilinear").find("prefill"), std::string::npos);
  EXPECT_NE(message_of("gru_iters: many").find("wrong type"), std::string::npos);
  EXPECT_NE(message_of("gru_iters: 0").find("gru_iters"), std::string::npos);
  EXPECT_NE(message_of("preset: huge").find("huge"), std::string::npos);
  EXPECT_NE(message_of("backbone:\n  pvt:\n    embed_dims: [1, 2]").find("4 entries"), std::string::npos);
  EXPECT_NE(message_of("[1, 2").find("test.yaml"), std::string::npos);
  EXPECT_THROW(load_model_options("/nonexistent/model.yaml"), ConfigError);
}

TEST(ModelOptions, ValidationNamesTheField) {
  auto o = preset("paper");
  o.backbone.pvt.num_heads[2] = 3;  // 320 is not divisible by 3
  try {
    o.validate();
    FAIL() << "expected an error";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("stage 3"), std::string::npos);
  }
  o = preset("paper");
  o.diffusion.sampling_steps = 0;
  EXPECT_THROW(o.validate(), std::invalid_argument);
}

}  // namespace
}  // namespace endoddc::model
