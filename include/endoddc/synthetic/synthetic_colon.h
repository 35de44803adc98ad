// Procedural colon scenes with exact depth: the project's own realistic test data.
//
// Geometry. The colon is a tube swept along a smooth centreline c(s) (s = arc length, mm) with a
// rotation-minimising frame (T, N, B). A wall point is
//     S(s, theta) = c(s) + r(s, theta) * (cos(theta) N(s) + sin(theta) B(s)),
// with the radius
//     r(s, theta) = R(s) * shape(s, theta) * (1 - fold(s, theta)) + wall_noise(s, theta)
//                   - bulges(s, theta),
// where R(s) varies slowly along the tube, shape() flattens the cross-section (elliptic) or lets
// one side sag inward (partly collapsed; 1 for the round default), fold() is a sum of haustral
// folds (sharp ridges at jittered spacing, strongest at `fold_lobes` places round the
// circumference, slightly tilted), wall_noise() is periodic value noise and bulges() a sum of
// seeded Gaussian bumps into the lumen. The centreline bends with a seeded smooth curvature.
//
// Rendering. The wall is tessellated on a (s, theta) grid and, per frame, every pixel's ray is
// intersected exactly with the first triangle it meets: a z-buffer pass finds the visible
// triangle, then the shading pass solves the ray-plane intersection of that triangle, which gives
// the z-depth (mm, along the optical axis) and the barycentric weights of the smooth normal and
// texture coordinates. So the depth is exact for the rendered surface, and RGB and depth come from
// the same intersection. Shading: one or more point lights (the endoscope's light guides; by
// default one at the camera centre), each contributing the radiance
//     exposure * strength * cone(l) * (d_ref / d)^2 * (albedo * n.l + specular * (n.h)^shininess)
// plus ambient * albedo, where d and l are the distance and direction from the surface point to
// the light, h the half vector between l and the direction to the camera, and cone() = cos^k of
// the angle between the emitted ray and the guide's axis (Lambert + Blinn-Phong; for a co-located
// light h = l; the normal carries a fine seeded micro-relief so highlights break up as on wet
// mucosa). Lights cast no shadows: guides a few mm from the lens see almost what the camera sees.
// Then natural vignetting cos^k, an optional Gaussian optical blur, optional automatic exposure
// (a gain that brings a luminance statistic of the frame to a target, so absolute brightness does
// not encode distance), display gamma, optional seeded sensor noise, 8-bit quantisation. The
// albedo is a mucosa colour with one of several textures (TissueTexture: weak mottling with
// vessel lines by default, iso-lines of a domain-warped noise field). Plain C++, one thread, no
// torch in the loops.
//
// Determinism. Every random quantity is a function of the seed (Rng and hash64, random.h); the
// same options and seed give the same bytes. Each feature draws from its own stream of the seed,
// so enabling one leaves the others' random numbers alone, and the default options (round tube,
// no bulges, mottled texture, one isotropic light at the lens, no blur, no automatic exposure)
// take the plain path of the renderer, whose frames a golden test pins: datasets written with
// the defaults stay reproducible.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "endoddc/data/depth_sample.h"
#include "endoddc/data/intrinsics.h"

namespace endoddc::synthetic {

/// Albedo patterns of the wall (ColonSceneOptions::texture). Each is described by its effect on
/// the linear albedo A(s, theta) (SyntheticColon::albedo_rgb), which the tests check.
enum class TissueTexture {
  /// Weak value-noise mottling (mottle_contrast) and sparse darker vessel lines (vessel_contrast):
  /// the default.
  kMottled,
  /// A dense, dark vessel network: the large and fine vessel fields at full weight plus a
  /// capillary field, 1.6 times wider than vessel_width and 1.5 times vessel_contrast (at most 1),
  /// mottling halved. At least twice the wall area of kMottled is darkened by vessels.
  kVascular,
  /// Low texture (where stereo matching and feature tracking fail): mottling at a quarter of
  /// mottle_contrast and no vessels. The albedo's spread is at most a quarter of kMottled's.
  kSmooth,
  /// Granular / speckled mucosa: fine granules (granule_contrast, granule_scale_mm) on the
  /// mottling, vessels at a third of vessel_contrast. At least twice kMottled's fine-scale
  /// variation (albedo change over a quarter millimetre).
  kGranular,
};
/// "mottled", "vascular", "smooth" or "granular".
const char* texture_name(TissueTexture texture);

/// Colour families of mucosa: base linear albedos (ColonSceneOptions::albedo_rgb).
enum class TissueColour {
  kPink,       ///< healthy pink mucosa {0.85, 0.22, 0.13} (the default albedo)
  kPale,       ///< pale, less perfused mucosa {0.80, 0.42, 0.34}
  kDeepRed,    ///< inflamed, strongly perfused mucosa {0.70, 0.10, 0.07}
  kYellowish,  ///< bile-stained or poorly cleansed wall {0.80, 0.52, 0.20}
};
/// The base linear albedo of a colour family.
std::array<double, 3> tissue_albedo_rgb(TissueColour colour);
/// "pink", "pale", "deep_red" or "yellowish".
const char* colour_name(TissueColour colour);

/// Geometry and appearance of one colon. Lengths in mm, relative amounts as fractions.
struct ColonSceneOptions {
  double length_mm = 500.0;  ///< centreline length (the camera path must end view_range before it)

  // Centreline.
  double curvature_per_mm = 0.012;      ///< typical curvature (1/mm) of each of the two bend axes
  double bend_wavelength_mm = 200.0;    ///< typical wavelength of the bends along the tube

  // Lumen.
  double radius_mm = 14.0;              ///< mean lumen radius R
  double radius_variation = 0.12;       ///< relative amplitude of R(s)'s slow change
  double radius_wavelength_mm = 90.0;   ///< typical wavelength of that change

  // Haustral folds.
  double fold_spacing_mm = 20.0;        ///< mean distance between folds along the tube
  double fold_spacing_jitter = 0.25;    ///< relative jitter of each gap (uniform, +-)
  double fold_height = 0.30;            ///< how far a fold reaches inward, fraction of R(s)
  double fold_height_jitter = 0.30;     ///< relative jitter of each fold's height (uniform, +-)
  double fold_width_mm = 2.2;           ///< Gaussian half-width of a fold's ridge along the tube
  int fold_lobes = 3;                   ///< maxima of a fold round the circumference (taeniae)
  double fold_lobe_contrast = 0.6;      ///< 0 = uniform ring; 1 = fold vanishes between the lobes
  double fold_tilt = 0.15;              ///< axial shift of a fold round the circumference, fraction of R

  // Cross-section shape: shape(s, theta) = (1 + flattening * cos(2 (theta - phi(s))))
  //                                       * (1 - a(s) * max(0, cos(theta - psi(s)))^2).
  // The orientations phi, psi drift by up to +-45 degrees from a seeded start and a(s) wanders in
  // [0, collapse], all with shape_wavelength_mm. The camera path follows the lumen's centre (see
  // CameraPathOptions).
  double flattening = 0.0;              ///< elliptic flattening: narrow / wide radius (1 - f) / (1 + f); 0 = round, < 0.5
  double collapse = 0.0;                ///< largest inward sag of one side, fraction of R (0 = none, < 0.7)
  double shape_wavelength_mm = 120.0;   ///< typical wavelength of phi, psi and a(s) along the tube

  // Local bulges into the lumen (mucosal swellings, small polyps): Gaussian bumps at seeded
  // places, bulges(s, theta) = sum_k h_k exp(-(ds^2 + (radius_mm * dtheta)^2) / (2 w^2)).
  double bulges_per_100mm = 0.0;        ///< mean number of bulges per 100 mm of tube; 0 = none
  double bulge_height_mm = 2.0;         ///< largest height h_k (each bulge draws 0.5..1 of it), < radius_mm / 2
  double bulge_width_mm = 3.0;          ///< Gaussian sigma w on the wall (mm along s and round the wall)

  // Wall displacement.
  double wall_noise_mm = 0.7;           ///< amplitude of the radial value noise
  double wall_noise_scale_mm = 7.0;     ///< its lattice spacing

  // Mucosa texture (texture coordinates are s and the arc length R * theta). The albedo is
  // clamped to [0, 1].
  TissueTexture texture = TissueTexture::kMottled;     ///< albedo pattern (see TissueTexture)
  std::array<double, 3> albedo_rgb{0.85, 0.22, 0.13};  ///< mean mucosa reflectance (linear RGB; tissue_albedo_rgb)
  double mottle_contrast = 0.08;        ///< relative albedo change of the mottling
  double mottle_scale_mm = 3.0;         ///< lattice spacing of the mottling
  double vessel_contrast = 0.45;        ///< albedo loss at a vessel's centre
  /// Fraction of vessel_contrast each channel loses at a vessel (blood absorbs green and blue far
  /// more than red).
  std::array<double, 3> vessel_absorption_rgb{0.35, 0.9, 0.8};
  double vessel_scale_mm = 7.0;         ///< lattice spacing of the large-vessel noise field
  double vessel_width = 0.05;           ///< vessel half-width, in units of that field's range
  double granule_contrast = 0.35;       ///< kGranular: relative albedo change of the granules, [0, 1)
  double granule_scale_mm = 0.5;        ///< kGranular: lattice spacing of the granules
  double bump_slope = 0.08;             ///< slope (rad) of the mucosa's micro-relief (breaks up highlights)
  double bump_scale_mm = 1.2;           ///< lattice spacing of that relief

  // Tessellation.
  double mesh_step_mm = 0.5;            ///< ring spacing along the tube (also the centreline table step)
  int mesh_segments = 160;              ///< vertices round the circumference

  /// Throws DataError("ColonSceneOptions", ...) for values that make no tube (negative sizes,
  /// curvature high enough for the wall to fold onto itself, flattening >= 0.5, collapse >= 0.7,
  /// bulges reaching half the radius, an unknown texture, ...).
  void validate() const;
};

/// One light source of the endoscope tip (a light-guide exit), in the camera frame (x right,
/// y down, z along the optical axis; mm).
struct LightGuide {
  std::array<double, 3> position_mm{0.0, 0.0, 0.0};  ///< exit position (within kMaxLightOffsetMm); 0 = at the lens
  std::array<double, 3> direction{0.0, 0.0, 1.0};    ///< axis of its emission cone (normalised here)
  double strength = 1.0;          ///< radiant intensity, relative to the light `exposure` refers to
  /// Emission falls off as cos^k of the angle between the emitted ray and `direction` (and is
  /// zero behind the exit); 0 = isotropic (no fall-off, also behind).
  double falloff_exponent = 0.0;
};

/// How the frame's linear radiance is scaled before gamma, as a camera's auto exposure does.
enum class AutoExposureMode {
  kNone,        ///< fixed exposure: brightness falls off with distance as rendered
  kMean,        ///< the mean luminance of the frame is brought to `target`
  kPercentile,  ///< the `percentile` quantile of the luminance is brought to `target`
};
/// "none", "mean" or "percentile".
const char* auto_exposure_name(AutoExposureMode mode);

/// Automatic exposure: gain = clamp(target / statistic, min_gain, max_gain), where the statistic
/// is taken over every pixel of the frame (what the sensor sees, after vignetting and blur) on
/// the linear luminance Y = 0.2126 R + 0.7152 G + 0.0722 B. It meters all pixels, not only those
/// with valid depth: a camera cannot know the depth label's range (max_depth_mm).
struct AutoExposureOptions {
  AutoExposureMode mode = AutoExposureMode::kNone;
  double target = 0.08;       ///< linear luminance the statistic is brought to (0.08 ~ 0.32 after gamma 2.2)
  double percentile = 0.95;   ///< kPercentile: quantile in (0, 1)
  double min_gain = 0.05;     ///< gain limits of the sensor (linear factors)
  double max_gain = 20.0;
};

/// Most light sources ColonRenderOptions::lights may hold.
constexpr size_t kMaxLightGuides = 4;
/// Farthest a light guide may sit from the lens (mm): farther is no endoscope tip.
constexpr double kMaxLightOffsetMm = 20.0;
/// Largest optical blur (pixels).
constexpr double kMaxBlurSigmaPx = 20.0;

/// Camera, light and sensor of a rendered frame.
struct ColonRenderOptions {
  int64_t height = 256;
  int64_t width = 320;
  /// Intrinsics at height x width; unset = C3VD scaled to the size (c3vd_camera().at_size).
  std::optional<data::Intrinsics> intrinsics;
  double max_depth_mm = 100.0;      ///< deeper pixels are rendered but have depth 0 (invalid)
  double near_mm = 0.5;             ///< near clipping distance
  double view_range_mm = 180.0;     ///< tube arc length rendered ahead of the camera (rays
                                    ///< beyond it see a dim far-lumen colour and have depth 0)
  double exposure = 0.9;            ///< linear radiance of a white wall facing a strength-1 light at d_ref
  double reference_distance_mm = 16.0;  ///< d_ref of the inverse-square fall-off
  /// The tip's light sources (1 to kMaxLightGuides); the default is one at the lens.
  std::vector<LightGuide> lights = std::vector<LightGuide>(1);
  double specular = 0.5;            ///< peak specular reflectance (white, wet mucosa)
  double shininess = 150.0;         ///< Blinn-Phong exponent: larger = smaller, sharper highlights
  double ambient = 0.01;            ///< light that reaches everything (scattering)
  double vignetting_exponent = 4.0; ///< cos^k fall-off off the optical axis; 0 = none
  double blur_sigma_px = 0.0;       ///< Gaussian optical blur of the RGB (sigma, pixels, <= kMaxBlurSigmaPx); 0 = none. Depth stays exact.
  AutoExposureOptions auto_exposure;  ///< default: none (fixed exposure)
  double gamma = 2.2;               ///< display gamma (value = linear^(1/gamma))
  double sensor_noise = 0.0;        ///< std. dev. of additive Gaussian noise on [0,1] values

  /// The intrinsics this frame uses (the explicit ones or C3VD scaled).
  data::Intrinsics resolved_intrinsics() const;
  /// Throws DataError("ColonRenderOptions", ...) for an empty image or a non-physical value
  /// (including no light guide or more than kMaxLightGuides, a guide beyond kMaxLightOffsetMm,
  /// all strengths 0, an auto-exposure percentile outside (0, 1) or min_gain > max_gain).
  void validate() const;
};

/// A rigid camera pose: world point = rotation * camera point + position.
struct CameraPose {
  std::array<double, 9> rotation{1, 0, 0, 0, 1, 0, 0, 0, 1};  ///< row-major world-from-camera
  std::array<double, 3> position_mm{0, 0, 0};                 ///< camera centre in the world
};

/// A smooth camera path along the tube: the camera at arc length s sits near the lumen's centre
/// and looks down the lumen, with seeded slow lateral offsets, wobble and roll. Consecutive frames
/// are step_mm apart, so sequences are temporally coherent. The lumen's centre is the centreline,
/// moved away from a collapsed side by half the sag; the offset shrinks with the narrowest
/// half-width of a flattened or collapsed cross-section, so the camera stays inside the wall.
struct CameraPathOptions {
  double start_mm = 20.0;          ///< arc length of frame 0
  double step_mm = 1.0;            ///< arc length between consecutive frames
  double lateral_offset = 0.30;    ///< largest distance from the centreline, fraction of R
  double look_ahead_mm = 35.0;     ///< the camera aims at the centreline this far ahead
  double wobble_deg = 12.0;        ///< largest yaw / pitch away from that aim
  double roll_wobble_deg = 20.0;   ///< largest roll change along the path (start roll is random)
  double wavelength_mm = 60.0;     ///< typical wavelength of offset, wobble and roll
  uint64_t seed = 0;               ///< path seed, mixed with the scene's seed
};

/// One rendered frame in plain buffers.
struct RenderedFrame {
  int64_t height = 0;
  int64_t width = 0;
  std::vector<uint8_t> rgb;       ///< H*W*3, row-major, RGB order, 8 bit
  std::vector<float> depth_mm;    ///< H*W, z-depth in mm, 0 = invalid (no wall or > max_depth)
  data::Intrinsics K;
  CameraPose pose;
};

/// Local frame of the centreline.
struct CentrelineFrame {
  std::array<double, 3> point;
  std::array<double, 3> tangent;
  std::array<double, 3> normal;
  std::array<double, 3> binormal;
};

class SyntheticColon {
 public:
  /// Builds the centreline, the folds and the wall mesh (a few ms); throws DataError for invalid
  /// options. The object is immutable afterwards: render() may be called from several threads.
  SyntheticColon(const ColonSceneOptions& options, uint64_t seed);
  ~SyntheticColon();
  SyntheticColon(SyntheticColon&&) noexcept;
  SyntheticColon& operator=(SyntheticColon&&) noexcept;

  const ColonSceneOptions& options() const;
  uint64_t seed() const;

  /// Centreline point and frame at arc length s (clamped to [0, length]; linear interpolation of
  /// the table, frame re-orthonormalised).
  CentrelineFrame centreline(double s_mm) const;
  /// Wall radius r(s, theta) in mm (the formula above, not the mesh).
  double radius_mm(double s_mm, double theta) const;
  /// Wall point S(s, theta) in world mm.
  std::array<double, 3> surface_point(double s_mm, double theta) const;
  /// Linear albedo (RGB in [0, 1]) of the wall at (s, theta): the texture the renderer shades.
  std::array<double, 3> albedo_rgb(double s_mm, double theta) const;

  /// Pose of the camera on a path when it is at arc length s.
  CameraPose camera_pose(const CameraPathOptions& path, double s_mm) const;
  /// Pose of frame `frame` of a path (s = start + frame * step).
  CameraPose path_pose(const CameraPathOptions& path, int64_t frame) const;
  /// The largest arc length a camera may have for frames rendered with `render`.
  double max_camera_s(const ColonRenderOptions& render) const;

  /// Renders one frame; noise_seed seeds the sensor noise (unused when sensor_noise = 0).
  /// Throws DataError for invalid render options.
  RenderedFrame render(const CameraPose& pose, const ColonRenderOptions& render,
                       uint64_t noise_seed = 0) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// The frame as a DepthSample (rgb / 255, sparse depth all zero).
data::DepthSample to_depth_sample(const RenderedFrame& frame, std::string id);

}  // namespace endoddc::synthetic
