// Procedural colon scenes with exact depth: the project's own realistic test data.
//
// Geometry. The colon is a tube swept along a smooth centreline c(s) (s = arc length, mm) with a
// rotation-minimising frame (T, N, B). A wall point is
//     S(s, theta) = c(s) + r(s, theta) * (cos(theta) N(s) + sin(theta) B(s)),
// with the radius
//     r(s, theta) = R(s) * (1 - fold(s, theta)) + wall_noise(s, theta),
// where R(s) varies slowly along the tube, fold() is a sum of haustral folds (sharp ridges at
// jittered spacing, strongest at `fold_lobes` places round the circumference, slightly tilted) and
// wall_noise() is periodic value noise. The centreline bends with a seeded smooth curvature.
//
// Rendering. The wall is tessellated on a (s, theta) grid and, per frame, every pixel's ray is
// intersected exactly with the first triangle it meets: a z-buffer pass finds the visible
// triangle, then the shading pass solves the ray-plane intersection of that triangle, which gives
// the z-depth (mm, along the optical axis) and the barycentric weights of the smooth normal and
// texture coordinates. So the depth is exact for the rendered surface, and RGB and depth come from
// the same intersection. Shading: a point light at the camera centre (endoscope), radiance
//     exposure * (d_ref / r)^2 * (albedo * n.l + specular * (n.l)^shininess) + ambient * albedo,
// (Lambert + Blinn-Phong, whose half vector equals l for a co-located light; the normal carries a
// fine seeded micro-relief so highlights break up as on wet mucosa), natural vignetting
// cos^k, display gamma, optional seeded sensor noise, 8-bit quantisation. The albedo is a pink
// mucosa colour with weak value-noise mottling and darker vessel lines (iso-lines of a
// domain-warped noise field). Plain C++, one thread, no torch in the loops.
//
// Determinism. Every random quantity is a function of the seed (Rng and hash64, random.h); the
// same options and seed give the same bytes.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "endoddc/data/depth_sample.h"
#include "endoddc/data/intrinsics.h"

namespace endoddc::data {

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

  // Wall displacement.
  double wall_noise_mm = 0.7;           ///< amplitude of the radial value noise
  double wall_noise_scale_mm = 7.0;     ///< its lattice spacing

  // Mucosa texture (texture coordinates are s and the arc length R * theta).
  std::array<double, 3> albedo_rgb{0.85, 0.22, 0.13};  ///< mean mucosa reflectance (linear RGB)
  double mottle_contrast = 0.08;        ///< relative albedo change of the mottling
  double mottle_scale_mm = 3.0;         ///< lattice spacing of the mottling
  double vessel_contrast = 0.45;        ///< albedo loss at a vessel's centre
  double vessel_scale_mm = 7.0;         ///< lattice spacing of the large-vessel noise field
  double vessel_width = 0.05;           ///< vessel half-width, in units of that field's range
  double bump_slope = 0.08;             ///< slope (rad) of the mucosa's micro-relief (breaks up highlights)
  double bump_scale_mm = 1.2;           ///< lattice spacing of that relief

  // Tessellation.
  double mesh_step_mm = 0.5;            ///< ring spacing along the tube (also the centreline table step)
  int mesh_segments = 160;              ///< vertices round the circumference

  /// Throws DataError("ColonSceneOptions", ...) for values that make no tube (negative sizes,
  /// curvature high enough for the wall to fold onto itself, ...).
  void validate() const;
};

/// Camera, light and sensor of a rendered frame.
struct ColonRenderOptions {
  int64_t height = 256;
  int64_t width = 320;
  /// Intrinsics at height x width; unset = C3VD scaled to the size (c3vd_camera().at_size).
  std::optional<Intrinsics> intrinsics;
  double max_depth_mm = 100.0;      ///< deeper pixels are rendered but have depth 0 (invalid)
  double near_mm = 0.5;             ///< near clipping distance
  double view_range_mm = 180.0;     ///< tube arc length rendered ahead of the camera (rays
                                    ///< beyond it see a dim far-lumen colour and have depth 0)
  double exposure = 0.9;            ///< linear radiance of a white wall facing the camera at d_ref
  double reference_distance_mm = 16.0;  ///< d_ref of the inverse-square fall-off
  double specular = 0.5;            ///< peak specular reflectance (white, wet mucosa)
  double shininess = 150.0;         ///< Blinn-Phong exponent: larger = smaller, sharper highlights
  double ambient = 0.01;            ///< light that reaches everything (scattering)
  double vignetting_exponent = 4.0; ///< cos^k fall-off off the optical axis; 0 = none
  double gamma = 2.2;               ///< display gamma (value = linear^(1/gamma))
  double sensor_noise = 0.0;        ///< std. dev. of additive Gaussian noise on [0,1] values

  /// The intrinsics this frame uses (the explicit ones or C3VD scaled).
  Intrinsics resolved_intrinsics() const;
  /// Throws DataError("ColonRenderOptions", ...) for an empty image or a non-physical value.
  void validate() const;
};

/// A rigid camera pose: world point = rotation * camera point + position.
struct CameraPose {
  std::array<double, 9> rotation{1, 0, 0, 0, 1, 0, 0, 0, 1};  ///< row-major world-from-camera
  std::array<double, 3> position_mm{0, 0, 0};                 ///< camera centre in the world
};

/// A smooth camera path along the tube: the camera at arc length s sits near the centreline and
/// looks down the lumen, with seeded slow lateral offsets, wobble and roll. Consecutive frames are
/// step_mm apart, so sequences are temporally coherent.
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
  Intrinsics K;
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
DepthSample to_depth_sample(const RenderedFrame& frame, std::string id);

}  // namespace endoddc::data
