#include "endoddc/synthetic/scene_randomization.h"

#include <algorithm>
#include <cmath>

#include "endoddc/data/data_error.h"
#include "endoddc/data/random.h"

namespace endoddc::synthetic {
// The data floor's types and helpers this file uses.
using data::DataError;
using data::Rng;
using data::mix_seed;
namespace {

constexpr double kDeg = M_PI / 180.0;
// Each group of quantities draws from its own stream of the settings seed, so changing one
// group's ranges or lists leaves the other groups' draws as they were.
constexpr uint64_t kLightStream = 1;
constexpr uint64_t kExposureStream = 2;
constexpr uint64_t kTissueStream = 3;
constexpr uint64_t kOpticsStream = 4;
constexpr uint64_t kShapeStream = 5;
constexpr uint64_t kFrameStream = 6;
// Bounds and equalities of outside_ranges() hold up to this (absolute; settings are O(1..100)).
constexpr double kTolerance = 1e-9;

void require(bool ok, const std::string& what) {
  if (!ok) throw DataError("SceneRandomization", what);
}

double uniform(Rng& rng, const ValueRange& r) { return r.min == r.max ? r.min : rng.uniform(r.min, r.max); }

double log_uniform(Rng& rng, const ValueRange& r) { return rng.log_uniform(r.min, r.max); }

template <typename T>
T pick(Rng& rng, const std::vector<T>& list) {
  return list[static_cast<size_t>(rng.below(list.size()))];
}

template <typename T>
bool listed(const std::vector<T>& list, T value) {
  return std::find(list.begin(), list.end(), value) != list.end();
}

bool inside(const ValueRange& r, double v) { return v >= r.min - kTolerance && v <= r.max + kTolerance; }

/// A guide in the lens plane at distance `offset` from the axis, at angle `azimuth` round it,
/// its axis tilted outward by `tilt` (radians).
LightGuide offset_guide(double offset, double azimuth, double tilt, double strength, double falloff) {
  LightGuide g;
  g.position_mm = {offset * std::cos(azimuth), offset * std::sin(azimuth), 0.0};
  g.direction = {std::sin(tilt) * std::cos(azimuth), std::sin(tilt) * std::sin(azimuth), std::cos(tilt)};
  g.strength = strength;
  g.falloff_exponent = falloff;
  return g;
}

double guide_offset(const LightGuide& g) { return std::hypot(g.position_mm[0], g.position_mm[1]); }

double guide_tilt_deg(const LightGuide& g) {
  const auto& d = g.direction;
  const double n = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
  return std::acos(std::clamp(d[2] / n, -1.0, 1.0)) / kDeg;
}

/// A range's value at its lower or upper end, for validate().
double end(const ValueRange& r, bool upper) { return upper ? r.max : r.min; }

/// The base settings with every range at its lower or upper end (lists at their first entry).
SceneSettings corner(const SceneRandomization& r, bool upper) {
  SceneSettings s;
  auto& sc = s.scene;
  auto& ro = s.render;
  const double offset = end(r.light_offset_mm, upper), tilt = end(r.light_tilt_deg, upper) * kDeg;
  const double falloff = end(r.light_falloff_exponent, upper);
  ro.lights = {offset_guide(offset, 0.0, tilt, 1.0, falloff),
               offset_guide(offset, M_PI, tilt, end(r.second_light_strength, upper), falloff)};
  ro.exposure = end(r.exposure, upper);
  ro.auto_exposure.mode = r.auto_exposure_modes.front();
  ro.auto_exposure.target = end(r.auto_exposure_target, upper);
  ro.exposure *= end(r.frame_exposure_jitter, upper);
  sc.texture = r.textures.front();
  const auto albedo = tissue_albedo_rgb(r.colours.front());
  for (int c = 0; c < 3; ++c) {
    sc.albedo_rgb[c] = std::min(1.0, albedo[c] * end(r.albedo_jitter, upper));
  }
  sc.mottle_contrast = end(r.mottle_contrast, upper);
  sc.vessel_contrast = end(r.vessel_contrast, upper);
  ro.specular = end(r.specular, upper);
  ro.shininess = end(r.shininess, upper);
  ro.ambient = end(r.ambient, upper);
  ro.gamma = end(r.gamma, upper);
  ro.vignetting_exponent = end(r.vignetting_exponent, upper);
  ro.blur_sigma_px = end(r.blur_sigma_px, upper);
  ro.sensor_noise = end(r.sensor_noise, upper);
  sc.radius_mm = end(r.radius_mm, upper);
  sc.fold_height = end(r.fold_height, upper);
  sc.flattening = end(r.flattening, upper);
  sc.collapse = end(r.collapse, upper);
  sc.bulges_per_100mm = end(r.bulges_per_100mm, upper);
  sc.bulge_height_mm = end(r.bulge_height_mm, upper);
  sc.wall_noise_mm = end(r.wall_noise_mm, upper);
  return s;
}

}  // namespace

const char* light_layout_name(LightLayout layout) {
  switch (layout) {
    case LightLayout::kCoLocated:
      return "co_located";
    case LightLayout::kSingleOffset:
      return "single_offset";
    case LightLayout::kDualOffset:
      return "dual_offset";
  }
  return "?";
}

void SceneRandomization::validate() const {
  require(!light_layouts.empty() && !auto_exposure_modes.empty() && !textures.empty() && !colours.empty(),
          "light_layouts, auto_exposure_modes, textures and colours must not be empty");
  const std::pair<const char*, const ValueRange*> ranges[] = {
      {"light_offset_mm", &light_offset_mm},
      {"light_tilt_deg", &light_tilt_deg},
      {"light_falloff_exponent", &light_falloff_exponent},
      {"second_light_strength", &second_light_strength},
      {"dual_light_separation_deg", &dual_light_separation_deg},
      {"exposure", &exposure},
      {"auto_exposure_target", &auto_exposure_target},
      {"frame_exposure_jitter", &frame_exposure_jitter},
      {"albedo_jitter", &albedo_jitter},
      {"mottle_contrast", &mottle_contrast},
      {"vessel_contrast", &vessel_contrast},
      {"specular", &specular},
      {"shininess", &shininess},
      {"ambient", &ambient},
      {"gamma", &gamma},
      {"vignetting_exponent", &vignetting_exponent},
      {"blur_sigma_px", &blur_sigma_px},
      {"sensor_noise", &sensor_noise},
      {"radius_mm", &radius_mm},
      {"fold_height", &fold_height},
      {"flattening", &flattening},
      {"collapse", &collapse},
      {"bulges_per_100mm", &bulges_per_100mm},
      {"bulge_height_mm", &bulge_height_mm},
      {"wall_noise_mm", &wall_noise_mm},
  };
  for (const auto& [name, r] : ranges) {
    require(std::isfinite(r->min) && std::isfinite(r->max) && r->min <= r->max && r->min >= 0.0,
            std::string(name) + " must be a finite range with 0 <= min <= max");
  }
  require(exposure.min > 0.0 && auto_exposure_target.min > 0.0 && frame_exposure_jitter.min > 0.0 &&
              shininess.min > 0.0,
          "the log-uniform ranges (exposure, auto_exposure_target, frame_exposure_jitter, shininess) "
          "must be positive");
  require(second_light_strength.max <= 1.0 && dual_light_separation_deg.max <= 180.0,
          "second_light_strength must lie in [0, 1] and dual_light_separation_deg in [0, 180]");
  require(albedo_jitter.min > 0.0, "albedo_jitter must be positive");
  // The renderer's own checks at both ends of every range (interactions between quantities,
  // such as bulge height against radius, are checked when a drawn scene is built).
  for (bool upper : {false, true}) {
    const auto s = corner(*this, upper);
    try {
      s.scene.validate();
      s.render.validate();
    } catch (const DataError& e) {
      require(false, std::string(upper ? "the upper" : "the lower") + " ends of the ranges give invalid settings: " +
                         e.what());
    }
  }
}

SceneRandomization training_randomization() { return SceneRandomization{}; }

SceneSettings draw_settings(const SceneRandomization& r, const SceneSettings& base, uint64_t seed) {
  r.validate();
  SceneSettings s = base;
  auto& sc = s.scene;
  auto& ro = s.render;

  // Every number of a group is drawn whatever the choices, so a choice never shifts later draws.
  Rng light(mix_seed(seed, kLightStream));
  const LightLayout layout = pick(light, r.light_layouts);
  const double falloff = uniform(light, r.light_falloff_exponent);
  const double azimuth = light.uniform(0.0, 2.0 * M_PI);
  const double offsets[2] = {uniform(light, r.light_offset_mm), uniform(light, r.light_offset_mm)};
  const double tilts[2] = {uniform(light, r.light_tilt_deg) * kDeg, uniform(light, r.light_tilt_deg) * kDeg};
  const double separation = uniform(light, r.dual_light_separation_deg) * kDeg * (light.bernoulli(0.5) ? 1.0 : -1.0);
  const double ratio = uniform(light, r.second_light_strength);
  switch (layout) {
    case LightLayout::kCoLocated: {
      LightGuide g;
      g.falloff_exponent = falloff;
      ro.lights = {g};
      break;
    }
    case LightLayout::kSingleOffset:
      ro.lights = {offset_guide(offsets[0], azimuth, tilts[0], 1.0, falloff)};
      break;
    case LightLayout::kDualOffset:
      // Strengths sum to 1: the pair is as bright as one guide of strength 1.
      ro.lights = {offset_guide(offsets[0], azimuth, tilts[0], 1.0 / (1.0 + ratio), falloff),
                   offset_guide(offsets[1], azimuth + separation, tilts[1], ratio / (1.0 + ratio), falloff)};
      break;
  }

  Rng exposure(mix_seed(seed, kExposureStream));
  ro.auto_exposure.mode = pick(exposure, r.auto_exposure_modes);
  ro.exposure = log_uniform(exposure, r.exposure);
  ro.auto_exposure.target = log_uniform(exposure, r.auto_exposure_target);

  Rng tissue(mix_seed(seed, kTissueStream));
  sc.texture = pick(tissue, r.textures);
  const auto albedo = tissue_albedo_rgb(pick(tissue, r.colours));
  for (int c = 0; c < 3; ++c) {
    sc.albedo_rgb[static_cast<size_t>(c)] = std::min(1.0, albedo[static_cast<size_t>(c)] * uniform(tissue, r.albedo_jitter));
  }
  sc.mottle_contrast = uniform(tissue, r.mottle_contrast);
  sc.vessel_contrast = uniform(tissue, r.vessel_contrast);
  ro.specular = uniform(tissue, r.specular);
  ro.shininess = log_uniform(tissue, r.shininess);
  ro.ambient = uniform(tissue, r.ambient);

  Rng optics(mix_seed(seed, kOpticsStream));
  ro.gamma = uniform(optics, r.gamma);
  ro.vignetting_exponent = uniform(optics, r.vignetting_exponent);
  ro.blur_sigma_px = uniform(optics, r.blur_sigma_px);
  ro.sensor_noise = uniform(optics, r.sensor_noise);

  Rng shape(mix_seed(seed, kShapeStream));
  sc.radius_mm = uniform(shape, r.radius_mm);
  sc.fold_height = uniform(shape, r.fold_height);
  sc.flattening = uniform(shape, r.flattening);
  sc.collapse = uniform(shape, r.collapse);
  sc.bulges_per_100mm = uniform(shape, r.bulges_per_100mm);
  sc.bulge_height_mm = uniform(shape, r.bulge_height_mm);
  sc.wall_noise_mm = uniform(shape, r.wall_noise_mm);
  return s;
}

double frame_exposure_factor(const SceneRandomization& r, uint64_t seed, int64_t frame) {
  Rng rng(mix_seed(mix_seed(seed, kFrameStream), static_cast<uint64_t>(frame)));
  return log_uniform(rng, r.frame_exposure_jitter);
}

std::vector<std::string> outside_ranges(const SceneRandomization& r, const SceneSettings& settings) {
  std::vector<std::string> out;
  auto flag = [&](bool ok, const char* name) {
    if (!ok && std::find(out.begin(), out.end(), name) == out.end()) out.emplace_back(name);
  };
  const auto& sc = settings.scene;
  const auto& ro = settings.render;

  // Lights: which layout the guides form, then that layout's quantities.
  const auto& lights = ro.lights;
  if (lights.size() == 1 && guide_offset(lights[0]) <= kTolerance && std::abs(lights[0].position_mm[2]) <= kTolerance) {
    flag(listed(r.light_layouts, LightLayout::kCoLocated), "light_layout");
    flag(guide_tilt_deg(lights[0]) <= kTolerance, "light_tilt_deg");
  } else if (lights.size() == 1 || lights.size() == 2) {
    flag(listed(r.light_layouts, lights.size() == 1 ? LightLayout::kSingleOffset : LightLayout::kDualOffset),
         "light_layout");
    for (const auto& g : lights) {
      flag(std::abs(g.position_mm[2]) <= kTolerance, "light_layout");
      flag(inside(r.light_offset_mm, guide_offset(g)), "light_offset_mm");
      flag(inside(r.light_tilt_deg, guide_tilt_deg(g)), "light_tilt_deg");
    }
    if (lights.size() == 2) {
      const double hi = std::max(lights[0].strength, lights[1].strength);
      const double lo = std::min(lights[0].strength, lights[1].strength);
      flag(hi > 0.0 && inside(r.second_light_strength, lo / hi), "second_light_strength");
      const double a0 = std::atan2(lights[0].position_mm[1], lights[0].position_mm[0]);
      const double a1 = std::atan2(lights[1].position_mm[1], lights[1].position_mm[0]);
      const double separation = std::abs(std::remainder(a1 - a0, 2.0 * M_PI)) / kDeg;
      flag(inside(r.dual_light_separation_deg, separation), "dual_light_separation_deg");
    }
  } else {
    flag(false, "light_layout");
  }
  for (const auto& g : lights) flag(inside(r.light_falloff_exponent, g.falloff_exponent), "light_falloff_exponent");

  flag(listed(r.auto_exposure_modes, ro.auto_exposure.mode), "auto_exposure_modes");
  flag(inside(r.exposure, ro.exposure), "exposure");
  if (ro.auto_exposure.mode != AutoExposureMode::kNone) {
    flag(inside(r.auto_exposure_target, ro.auto_exposure.target), "auto_exposure_target");
  }

  flag(listed(r.textures, sc.texture), "textures");
  // The albedo is inside when it is some listed family's albedo times factors in albedo_jitter
  // (clamped to 1 as drawn); a family's box that is not listed makes it outside in colours.
  bool in_listed = false, in_any = false;
  for (TissueColour c : {TissueColour::kPink, TissueColour::kPale, TissueColour::kDeepRed, TissueColour::kYellowish}) {
    const auto base = tissue_albedo_rgb(c);
    bool in_box = true;
    for (size_t ch = 0; ch < 3; ++ch) {
      const double lo = std::min(1.0, base[ch] * r.albedo_jitter.min);
      const double hi = std::min(1.0, base[ch] * r.albedo_jitter.max);
      in_box = in_box && sc.albedo_rgb[ch] >= lo - kTolerance && sc.albedo_rgb[ch] <= hi + kTolerance;
    }
    in_any = in_any || in_box;
    in_listed = in_listed || (in_box && listed(r.colours, c));
  }
  flag(in_any, "albedo_jitter");
  flag(!in_any || in_listed, "colours");
  flag(inside(r.mottle_contrast, sc.mottle_contrast), "mottle_contrast");
  flag(inside(r.vessel_contrast, sc.vessel_contrast), "vessel_contrast");
  flag(inside(r.specular, ro.specular), "specular");
  flag(inside(r.shininess, ro.shininess), "shininess");
  flag(inside(r.ambient, ro.ambient), "ambient");

  flag(inside(r.gamma, ro.gamma), "gamma");
  flag(inside(r.vignetting_exponent, ro.vignetting_exponent), "vignetting_exponent");
  flag(inside(r.blur_sigma_px, ro.blur_sigma_px), "blur_sigma_px");
  flag(inside(r.sensor_noise, ro.sensor_noise), "sensor_noise");

  flag(inside(r.radius_mm, sc.radius_mm), "radius_mm");
  flag(inside(r.fold_height, sc.fold_height), "fold_height");
  flag(inside(r.flattening, sc.flattening), "flattening");
  flag(inside(r.collapse, sc.collapse), "collapse");
  flag(inside(r.bulges_per_100mm, sc.bulges_per_100mm), "bulges_per_100mm");
  // The bulge height matters only where there are bulges.
  if (sc.bulges_per_100mm > 0.0) flag(inside(r.bulge_height_mm, sc.bulge_height_mm), "bulge_height_mm");
  flag(inside(r.wall_noise_mm, sc.wall_noise_mm), "wall_noise_mm");
  return out;
}

std::vector<HeldOutSetting> held_out_settings() {
  return {HeldOutSetting::kLightPlacement, HeldOutSetting::kExposureMode, HeldOutSetting::kTissue,
          HeldOutSetting::kWallShape, HeldOutSetting::kAll};
}

const char* held_out_name(HeldOutSetting setting) {
  switch (setting) {
    case HeldOutSetting::kLightPlacement:
      return "light_placement";
    case HeldOutSetting::kExposureMode:
      return "exposure_mode";
    case HeldOutSetting::kTissue:
      return "tissue";
    case HeldOutSetting::kWallShape:
      return "wall_shape";
    case HeldOutSetting::kAll:
      return "all";
  }
  return "?";
}

SceneSettings held_out(HeldOutSetting setting, const SceneSettings& base) {
  SceneSettings s = base;
  const bool all = setting == HeldOutSetting::kAll;
  if (all || setting == HeldOutSetting::kLightPlacement) {
    s.render.lights = {offset_guide(7.0, 0.25 * M_PI, 20.0 * kDeg, 1.0, 4.0)};
  }
  if (all || setting == HeldOutSetting::kExposureMode) {
    s.render.auto_exposure.mode = AutoExposureMode::kPercentile;
    s.render.auto_exposure.percentile = 0.9;
    s.render.auto_exposure.target = 0.25;
  }
  if (all || setting == HeldOutSetting::kTissue) {
    s.scene.texture = TissueTexture::kGranular;
    s.scene.albedo_rgb = tissue_albedo_rgb(TissueColour::kYellowish);
  }
  if (all || setting == HeldOutSetting::kWallShape) {
    s.scene.flattening = 0.35;
    s.scene.collapse = 0.5;
    s.scene.bulges_per_100mm = 8.0;
    s.scene.bulge_height_mm = 4.0;
  }
  return s;
}

}  // namespace endoddc::synthetic
