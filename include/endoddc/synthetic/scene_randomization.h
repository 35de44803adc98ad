// Randomized renderer settings for training, and fixed settings held out from them.
//
// A network trained on one renderer setting learns that setting's photometry: with the light at
// the camera and a fixed exposure, brightness alone encodes distance, and the net fails on a
// differently lit, exposed or textured scene (DESIGN.md §6). So training data varies what real
// endoscopes vary. A SceneRandomization holds, for every quantity it varies, the range (or list)
// it is drawn from; each sequence of a SyntheticColonDataset with a randomization draws its own
// scene and render settings from it (draw_settings), seeded by the dataset seed and the sequence
// index only, and each frame may jitter the exposure on top (frame_exposure_factor).
//
// The held-out settings (held_out()) are fixed settings that lie outside the training ranges in
// one documented respect each (and all together), for measuring robustness on settings never
// trained on; outside_ranges() names the quantities that put a setting outside, and the tests
// assert that each held-out setting is outside exactly where documented.
//
// Draws. A ValueRange is drawn uniformly, except the scale-like quantities documented as
// log-uniform (exposure, auto-exposure target, frame exposure jitter, shininess); lists are drawn
// uniformly. min == max fixes a quantity; a list of one fixes a choice.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "endoddc/synthetic/synthetic_colon.h"

namespace endoddc::synthetic {

/// A closed interval [min, max] of one quantity (min == max: fixed).
struct ValueRange {
  double min = 0.0;
  double max = 0.0;
  bool contains(double value) const { return value >= min && value <= max; }
};

/// Arrangements of the endoscope tip's light guides that a randomization draws from.
enum class LightLayout {
  kCoLocated,     ///< one guide at the lens (position 0), axis along the optical axis
  kSingleOffset,  ///< one guide off-axis in the lens plane (z = 0), tilted outward
  kDualOffset,    ///< two guides off-axis on roughly opposite sides, tilted outward
};
/// "co_located", "single_offset" or "dual_offset".
const char* light_layout_name(LightLayout layout);

/// The settings of one scene: its geometry and appearance, and how it is rendered.
struct SceneSettings {
  ColonSceneOptions scene;
  ColonRenderOptions render;
};

/// The ranges every randomized quantity is drawn from. Quantities not listed (image size,
/// intrinsics, depth range, view range, tessellation, tube length and centreline, fold layout)
/// are the base settings'. The defaults are the training ranges (training_randomization()).
struct SceneRandomization {
  // Light placement (ColonRenderOptions::lights, camera frame, mm). An offset guide sits in the
  // lens plane at distance light_offset_mm from the optical axis, at a uniform angle round it,
  // its axis tilted outward by light_tilt_deg.
  std::vector<LightLayout> light_layouts{LightLayout::kCoLocated, LightLayout::kSingleOffset,
                                         LightLayout::kDualOffset};
  ValueRange light_offset_mm{1.5, 4.5};          ///< each offset guide's distance from the axis
  ValueRange light_tilt_deg{0.0, 10.0};          ///< each offset guide's outward tilt
  ValueRange light_falloff_exponent{0.0, 2.0};   ///< cos^k cone of every guide (one k per scene)
  ValueRange second_light_strength{0.6, 1.0};    ///< kDualOffset: weaker / stronger guide's strength
  ValueRange dual_light_separation_deg{150.0, 180.0};  ///< kDualOffset: angle between the guides round the axis

  // Exposure. The guides' strengths sum to 1, so `exposure` keeps its meaning.
  std::vector<AutoExposureMode> auto_exposure_modes{AutoExposureMode::kNone, AutoExposureMode::kMean};
  ValueRange exposure{0.3, 2.5};                 ///< ColonRenderOptions::exposure, log-uniform
  ValueRange auto_exposure_target{0.04, 0.14};   ///< linear luminance (when AE is on), log-uniform
  /// Factor on the sequence's exposure drawn anew for every frame, log-uniform: the brightness of
  /// one wall changes between frames without AE, and AE has something to compensate.
  ValueRange frame_exposure_jitter{0.8, 1.25};

  // Tissue. The albedo is a colour family's (tissue_albedo_rgb) times a per-channel factor.
  std::vector<TissueTexture> textures{TissueTexture::kMottled, TissueTexture::kVascular,
                                      TissueTexture::kSmooth};
  std::vector<TissueColour> colours{TissueColour::kPink, TissueColour::kPale, TissueColour::kDeepRed};
  ValueRange albedo_jitter{0.85, 1.15};          ///< per-channel factor on the family's albedo
  ValueRange mottle_contrast{0.03, 0.15};
  ValueRange vessel_contrast{0.2, 0.6};
  ValueRange specular{0.2, 0.8};
  ValueRange shininess{60.0, 300.0};             ///< log-uniform
  ValueRange ambient{0.0, 0.03};

  // Optics and sensor.
  ValueRange gamma{1.8, 2.6};
  ValueRange vignetting_exponent{2.0, 6.0};
  ValueRange blur_sigma_px{0.0, 1.0};
  ValueRange sensor_noise{0.0, 0.02};

  // Wall shape (ColonSceneOptions).
  ValueRange radius_mm{11.0, 17.0};
  ValueRange fold_height{0.15, 0.40};
  ValueRange flattening{0.0, 0.25};
  ValueRange collapse{0.0, 0.30};
  ValueRange bulges_per_100mm{0.0, 4.0};
  ValueRange bulge_height_mm{1.0, 3.0};
  ValueRange wall_noise_mm{0.3, 1.0};

  /// Throws DataError("SceneRandomization", ...) for an empty list, min > max, or a range that
  /// reaches values the renderer rejects (e.g. flattening >= 0.5, a non-positive exposure).
  void validate() const;
};

/// The documented training ranges (the defaults of SceneRandomization).
SceneRandomization training_randomization();

/// `base` with every quantity of `randomization` drawn from it with `seed`: a function of its
/// arguments only (same arguments, same settings). Throws DataError for an invalid randomization.
SceneSettings draw_settings(const SceneRandomization& randomization, const SceneSettings& base, uint64_t seed);

/// The per-frame exposure factor of frame `frame` of a sequence whose settings were drawn with
/// `seed` (log-uniform in frame_exposure_jitter).
double frame_exposure_factor(const SceneRandomization& randomization, uint64_t seed, int64_t frame);

/// The names of the randomized quantities of `settings` outside `randomization` (the field names
/// of SceneRandomization; "light_layout" when the lights match no allowed layout); empty when the
/// settings could have been drawn. Values equal within 1e-9 of a bound count as inside.
std::vector<std::string> outside_ranges(const SceneRandomization& randomization, const SceneSettings& settings);

/// Settings held out from the training ranges, for cross-setting evaluation. Each changes only
/// the quantities named here on its base; the default base lies inside the training ranges.
enum class HeldOutSetting {
  /// One guide 7 mm off-axis (training: at most 4.5 mm), tilted outward 20 degrees (training: at
  /// most 10) with a narrow cos^4 cone (training: k <= 2).
  kLightPlacement,
  /// Auto exposure on the 90th luminance percentile (training: none or mean) with target 0.25
  /// (training: at most 0.14).
  kExposureMode,
  /// Granular texture (not a training texture) on a yellowish wall (not a training colour).
  kTissue,
  /// A strongly flattened (0.35; training <= 0.25), collapsed (0.5; training <= 0.3) wall with
  /// many high bulges (8 per 100 mm, 4 mm; training <= 4, <= 3 mm).
  kWallShape,
  /// All of the above together.
  kAll,
};
/// Every held-out setting, in the order above.
std::vector<HeldOutSetting> held_out_settings();
/// "light_placement", "exposure_mode", "tissue", "wall_shape" or "all".
const char* held_out_name(HeldOutSetting setting);
/// The held-out setting applied to `base` (pass a dataset's own scene and render to keep its
/// image size, intrinsics and tube length).
SceneSettings held_out(HeldOutSetting setting, const SceneSettings& base = {});

}  // namespace endoddc::synthetic
