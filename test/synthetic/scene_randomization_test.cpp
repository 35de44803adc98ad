#include "endoddc/synthetic/scene_randomization.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <set>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "endoddc/data/data_error.h"

namespace endoddc::synthetic {
// The data floor's types and helpers this file uses.
using data::DataError;
namespace {

// Every quantity a randomization draws, printed exactly (for equality of settings).
std::string describe(const SceneSettings& s) {
  std::string out;
  auto add = [&out](const char* name, double v) {
    char buf[64];
    std::snprintf(buf, sizeof(buf), "%s=%.17g ", name, v);
    out += buf;
  };
  const auto& sc = s.scene;
  const auto& ro = s.render;
  for (const auto& l : ro.lights) {
    for (double v : l.position_mm) add("light_position", v);
    for (double v : l.direction) add("light_direction", v);
    add("light_strength", l.strength);
    add("light_falloff", l.falloff_exponent);
  }
  add("ae_mode", static_cast<double>(ro.auto_exposure.mode));
  add("ae_target", ro.auto_exposure.target);
  add("exposure", ro.exposure);
  add("texture", static_cast<double>(sc.texture));
  for (double v : sc.albedo_rgb) add("albedo", v);
  add("mottle", sc.mottle_contrast);
  add("vessel", sc.vessel_contrast);
  add("specular", ro.specular);
  add("shininess", ro.shininess);
  add("ambient", ro.ambient);
  add("gamma", ro.gamma);
  add("vignetting", ro.vignetting_exponent);
  add("blur", ro.blur_sigma_px);
  add("noise", ro.sensor_noise);
  add("radius", sc.radius_mm);
  add("fold_height", sc.fold_height);
  add("flattening", sc.flattening);
  add("collapse", sc.collapse);
  add("bulges", sc.bulges_per_100mm);
  add("bulge_height", sc.bulge_height_mm);
  add("wall_noise", sc.wall_noise_mm);
  return out;
}

std::set<std::string> outside(const SceneSettings& s) {
  const auto names = outside_ranges(training_randomization(), s);
  return {names.begin(), names.end()};
}

TEST(SceneRandomization, SameSeedGivesTheSameSettings) {
  const auto r = training_randomization();
  const SceneSettings base;
  EXPECT_EQ(describe(draw_settings(r, base, 7)), describe(draw_settings(r, base, 7)));
  EXPECT_NE(describe(draw_settings(r, base, 7)), describe(draw_settings(r, base, 8)));
  // Quantities that are not randomized come from the base.
  SceneSettings other = base;
  other.render.height = 64;
  other.scene.mesh_segments = 96;
  const auto a = draw_settings(r, base, 7), b = draw_settings(r, other, 7);
  EXPECT_EQ(describe(a), describe(b));
  EXPECT_EQ(b.render.height, 64);
  EXPECT_EQ(b.scene.mesh_segments, 96);
  EXPECT_EQ(a.render.width, base.render.width);
  EXPECT_EQ(a.scene.length_mm, base.scene.length_mm);
}

// Every draw lies inside its range, and over many draws every listed choice occurs.
TEST(SceneRandomization, DrawsLieInsideTheRanges) {
  const auto r = training_randomization();
  std::set<LightLayout> layouts;
  std::set<AutoExposureMode> modes;
  std::set<TissueTexture> textures;
  std::set<std::string> distinct;
  for (uint64_t seed = 0; seed < 300; ++seed) {
    const auto s = draw_settings(r, {}, seed);
    EXPECT_TRUE(outside(s).empty()) << "seed " << seed << ": " << *outside(s).begin();
    distinct.insert(describe(s));
    // A few quantities checked directly, not through outside_ranges().
    EXPECT_TRUE(r.exposure.contains(s.render.exposure));
    EXPECT_TRUE(r.radius_mm.contains(s.scene.radius_mm));
    EXPECT_TRUE(r.collapse.contains(s.scene.collapse));
    EXPECT_TRUE(r.blur_sigma_px.contains(s.render.blur_sigma_px));
    EXPECT_TRUE(r.gamma.contains(s.render.gamma));
    ASSERT_GE(s.render.lights.size(), 1u);
    ASSERT_LE(s.render.lights.size(), 2u);
    double strength = 0.0;
    for (const auto& l : s.render.lights) {
      EXPECT_LE(std::hypot(l.position_mm[0], l.position_mm[1]), r.light_offset_mm.max + 1e-12);
      EXPECT_EQ(l.position_mm[2], 0.0);
      strength += l.strength;
    }
    EXPECT_NEAR(strength, 1.0, 1e-12);
    const bool at_lens = s.render.lights.size() == 1 && s.render.lights[0].position_mm[0] == 0.0 &&
                         s.render.lights[0].position_mm[1] == 0.0;
    layouts.insert(s.render.lights.size() == 2 ? LightLayout::kDualOffset
                                               : at_lens ? LightLayout::kCoLocated : LightLayout::kSingleOffset);
    modes.insert(s.render.auto_exposure.mode);
    textures.insert(s.scene.texture);
    EXPECT_NE(s.scene.texture, TissueTexture::kGranular);
    EXPECT_NE(s.render.auto_exposure.mode, AutoExposureMode::kPercentile);
    // Every draw builds a valid scene and render.
    EXPECT_NO_THROW(s.scene.validate());
    EXPECT_NO_THROW(s.render.validate());
  }
  EXPECT_EQ(layouts.size(), r.light_layouts.size());
  EXPECT_EQ(modes.size(), r.auto_exposure_modes.size());
  EXPECT_EQ(textures.size(), r.textures.size());
  EXPECT_EQ(distinct.size(), 300u);
}

// The default settings lie inside the training ranges; each held-out setting lies outside in
// exactly the quantities it documents.
TEST(SceneRandomization, HeldOutSettingsLieOutsideTheTrainingRanges) {
  const auto r = training_randomization();
  EXPECT_TRUE(outside(SceneSettings{}).empty());
  using Names = std::set<std::string>;
  const Names light{"light_offset_mm", "light_tilt_deg", "light_falloff_exponent"};
  const Names exposure{"auto_exposure_modes", "auto_exposure_target"};
  const Names tissue{"textures", "colours"};
  const Names shape{"flattening", "collapse", "bulges_per_100mm", "bulge_height_mm"};
  Names all;
  for (const auto* n : {&light, &exposure, &tissue, &shape}) all.insert(n->begin(), n->end());
  EXPECT_EQ(outside(held_out(HeldOutSetting::kLightPlacement)), light);
  EXPECT_EQ(outside(held_out(HeldOutSetting::kExposureMode)), exposure);
  EXPECT_EQ(outside(held_out(HeldOutSetting::kTissue)), tissue);
  EXPECT_EQ(outside(held_out(HeldOutSetting::kWallShape)), shape);
  EXPECT_EQ(outside(held_out(HeldOutSetting::kAll)), all);

  // The same, asserted on the values themselves.
  const auto l = held_out(HeldOutSetting::kLightPlacement).render.lights;
  ASSERT_EQ(l.size(), 1u);
  EXPECT_GT(std::hypot(l[0].position_mm[0], l[0].position_mm[1]), r.light_offset_mm.max);
  EXPECT_GT(l[0].falloff_exponent, r.light_falloff_exponent.max);
  const auto e = held_out(HeldOutSetting::kExposureMode).render.auto_exposure;
  EXPECT_TRUE(std::find(r.auto_exposure_modes.begin(), r.auto_exposure_modes.end(), e.mode) ==
              r.auto_exposure_modes.end());
  EXPECT_GT(e.target, r.auto_exposure_target.max);
  const auto t = held_out(HeldOutSetting::kTissue).scene;
  EXPECT_TRUE(std::find(r.textures.begin(), r.textures.end(), t.texture) == r.textures.end());
  EXPECT_EQ(t.albedo_rgb, tissue_albedo_rgb(TissueColour::kYellowish));
  EXPECT_TRUE(std::find(r.colours.begin(), r.colours.end(), TissueColour::kYellowish) == r.colours.end());
  const auto w = held_out(HeldOutSetting::kWallShape).scene;
  EXPECT_GT(w.flattening, r.flattening.max);
  EXPECT_GT(w.collapse, r.collapse.max);
  EXPECT_GT(w.bulges_per_100mm, r.bulges_per_100mm.max);
  EXPECT_GT(w.bulge_height_mm, r.bulge_height_mm.max);

  // A held-out setting changes only its own quantities of the base.
  SceneSettings base;
  base.render.height = 48;
  base.render.width = 60;
  base.scene.length_mm = 320.0;
  const auto h = held_out(HeldOutSetting::kExposureMode, base);
  EXPECT_EQ(h.render.height, 48);
  EXPECT_EQ(h.scene.length_mm, 320.0);
  EXPECT_EQ(describe({h.scene, base.render}), describe(base));
  EXPECT_EQ(held_out_settings().size(), 5u);
  EXPECT_STREQ(held_out_name(HeldOutSetting::kAll), "all");
}

// outside_ranges() finds single quantities moved out of their range.
TEST(SceneRandomization, OutsideRangesNamesTheQuantity) {
  SceneSettings s;
  s.render.gamma = 3.0;
  EXPECT_EQ(outside(s), std::set<std::string>{"gamma"});
  s = {};
  s.scene.albedo_rgb = {0.5, 0.5, 0.5};
  EXPECT_EQ(outside(s), std::set<std::string>{"albedo_jitter"});
  s = {};
  s.render.lights.resize(3);
  EXPECT_EQ(outside(s), std::set<std::string>{"light_layout"});
  s = {};
  s.render.lights[0].position_mm = {3.0, 0.0, 0.0};
  EXPECT_TRUE(outside(s).empty());
  s.render.lights[0].position_mm = {3.0, 0.0, 2.0};
  EXPECT_EQ(outside(s), std::set<std::string>{"light_layout"});
  // The bulge height counts only where there are bulges.
  s = {};
  s.scene.bulge_height_mm = 10.0;
  EXPECT_TRUE(outside(s).empty());
  s.scene.bulges_per_100mm = 1.0;
  EXPECT_EQ(outside(s), std::set<std::string>{"bulge_height_mm"});
}

TEST(SceneRandomization, FrameExposureFactorIsSeededAndInRange) {
  const auto r = training_randomization();
  std::set<double> seen;
  for (int64_t f = 0; f < 50; ++f) {
    const double k = frame_exposure_factor(r, 5, f);
    EXPECT_EQ(k, frame_exposure_factor(r, 5, f));
    EXPECT_TRUE(r.frame_exposure_jitter.contains(k)) << k;
    seen.insert(k);
  }
  EXPECT_EQ(seen.size(), 50u);
  EXPECT_NE(frame_exposure_factor(r, 5, 0), frame_exposure_factor(r, 6, 0));
  SceneRandomization fixed = r;
  fixed.frame_exposure_jitter = {1.0, 1.0};
  EXPECT_EQ(frame_exposure_factor(fixed, 5, 3), 1.0);
}

// Each held-out setting renders a usable frame (the camera stays inside the wall).
TEST(SceneRandomization, HeldOutSettingsRender) {
  SceneSettings base;
  base.render.height = 48;
  base.render.width = 60;
  base.scene.length_mm = 320.0;
  for (HeldOutSetting h : held_out_settings()) {
    const auto s = held_out(h, base);
    const SyntheticColon colon(s.scene, 2);
    for (int frame : {0, 40, 80}) {
      const auto f = colon.render(colon.path_pose({}, frame), s.render);
      size_t valid = 0;
      for (float z : f.depth_mm) valid += z > 0.0f;
      EXPECT_GT(valid, 0.8 * f.depth_mm.size()) << held_out_name(h) << " frame " << frame;
      double mean = 0.0;
      for (uint8_t v : f.rgb) mean += v;
      mean /= f.rgb.size();
      EXPECT_GT(mean, 10.0) << held_out_name(h);
      EXPECT_LT(mean, 200.0) << held_out_name(h);
    }
  }
}

TEST(SceneRandomization, RejectsBadRanges) {
  auto bad = [](auto change) {
    SceneRandomization r;
    change(r);
    return r;
  };
  EXPECT_NO_THROW(training_randomization().validate());
  EXPECT_THROW(bad([](auto& r) { r.textures.clear(); }).validate(), DataError);
  EXPECT_THROW(bad([](auto& r) { r.light_layouts.clear(); }).validate(), DataError);
  EXPECT_THROW(bad([](auto& r) { r.gamma = {2.5, 2.0}; }).validate(), DataError);
  EXPECT_THROW(bad([](auto& r) { r.exposure = {0.0, 1.0}; }).validate(), DataError);
  EXPECT_THROW(bad([](auto& r) { r.flattening = {0.0, 0.6}; }).validate(), DataError);
  EXPECT_THROW(bad([](auto& r) { r.light_offset_mm = {1.0, 40.0}; }).validate(), DataError);
  EXPECT_THROW(bad([](auto& r) { r.blur_sigma_px = {-1.0, 1.0}; }).validate(), DataError);
  EXPECT_THROW(draw_settings(bad([](auto& r) { r.colours.clear(); }), {}, 0), DataError);
}

}  // namespace
}  // namespace endoddc::synthetic
