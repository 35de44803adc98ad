#include "endoddc/synthetic/synthetic_colon.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>

#include "endoddc/data/data_error.h"
#include "endoddc/data/random.h"
#include "noise_field.h"
#include "vec3.h"

namespace endoddc::synthetic {
// The data floor's types and helpers this file uses.
using data::DataError;
using data::DepthSample;
using data::Intrinsics;
using data::Rng;
using data::c3vd_camera;
using data::mix_seed;
namespace {

constexpr double kTwoPi = 2.0 * M_PI;
// Streams of the scene seed, so that adding a feature never changes the others' numbers.
constexpr uint64_t kCentrelineStream = 1;
constexpr uint64_t kRadiusStream = 2;
constexpr uint64_t kFoldStream = 3;
constexpr uint64_t kWallNoiseStream = 4;
constexpr uint64_t kTextureStream = 5;
constexpr uint64_t kPathStream = 6;
constexpr uint64_t kShapeStream = 7;
constexpr uint64_t kBulgeStream = 8;
// A fold's ridge is negligible (exp(-16)) beyond this many half-widths.
constexpr double kFoldReach = 4.0;
// Folds never close the lumen: their summed relative height is capped.
constexpr double kMaxFoldFraction = 0.85;
// The swept circle stays free of self-intersection while curvature * radius is below this.
constexpr double kMaxCurvatureRadius = 0.8;
// Bins of the linear-to-8-bit table.
constexpr int kCodeBins = 4096;
// Specular terms below this are skipped (saves a pow per pixel).
constexpr double kSpecularCutoff = 1e-4;
// Limits of the cross-section shape: beyond them the narrow axis or the collapsed side pinches
// the lumen (with folds on top) and leaves the camera path no room.
constexpr double kMaxFlattening = 0.5;
constexpr double kMaxCollapse = 0.7;
// How far (radians) the flattening and collapse orientations drift from their seeded start.
constexpr double kShapeDrift = 0.25 * M_PI;
// A bulge is negligible (exp(-8)) beyond this many sigmas.
constexpr double kBulgeReach = 4.0;
// Blur kernels reach this many sigmas (the cut tail weighs 0.3 %).
constexpr double kBlurReach = 3.0;
// Linear luminance (Rec. 709 primaries) that automatic exposure meters.
constexpr double kLumaR = 0.2126, kLumaG = 0.7152, kLumaB = 0.0722;
// Texture constants (TissueTexture documents their effect).
constexpr double kVascularWidth = 1.6;       // vessel width factor of kVascular
constexpr double kVascularContrast = 1.5;    // its vessel darkening, factor on vessel_contrast
constexpr double kVascularMottle = 0.5;      // its mottling, fraction of mottle_contrast
constexpr double kCapillaryScale = 0.2;      // capillary lattice, fraction of vessel_scale_mm
constexpr double kCapillaryWeight = 0.7;     // their darkening relative to large vessels
constexpr double kSmoothMottle = 0.25;       // kSmooth's mottling, fraction of mottle_contrast
constexpr double kGranularVessels = 1.0 / 3.0;  // kGranular's vessel contrast, fraction

void require(bool ok, const char* where, const std::string& what) {
  if (!ok) throw DataError(where, what);
}

/// A smooth seeded function of arc length with |f| <= 1: a sum of sinusoids of random
/// wavelength around `wavelength` and random phase.
class SmoothCurve {
 public:
  SmoothCurve() = default;
  SmoothCurve(Rng& rng, double wavelength, int waves = 3) {
    double total = 0.0;
    for (int i = 0; i < waves; ++i) {
      Wave w;
      w.amplitude = rng.uniform(0.5, 1.0);
      w.k = kTwoPi / (wavelength * rng.uniform(0.6, 1.6));
      w.phase = rng.uniform(0.0, kTwoPi);
      total += w.amplitude;
      waves_.push_back(w);
    }
    for (auto& w : waves_) w.amplitude /= total;
  }
  double operator()(double s) const {
    double v = 0.0;
    for (const auto& w : waves_) v += w.amplitude * std::sin(w.k * s + w.phase);
    return v;
  }

 private:
  struct Wave {
    double amplitude, k, phase;
  };
  std::vector<Wave> waves_;
};

struct Bulge {
  double s;       // arc length of its centre
  double theta;   // angle of its centre
  double height;  // mm, into the lumen
};

struct Fold {
  double s;           // arc length of the ridge
  double height;      // fraction of R(s)
  double lobe_phase;  // angle of a lobe maximum
  double tilt_mm;     // axial shift amplitude round the circumference
  double tilt_phase;
};

// One vertex of the per-frame mesh, in camera coordinates.
struct CamVertex {
  double x, y, z;     // mm
  double nx, ny, nz;  // smooth inward normal
  double s, theta;    // texture coordinates
  double u, v;        // projection (valid when z >= near)
};

CamVertex lerp(const CamVertex& a, const CamVertex& b, double t) {
  CamVertex r;
  r.x = a.x + t * (b.x - a.x);
  r.y = a.y + t * (b.y - a.y);
  r.z = a.z + t * (b.z - a.z);
  r.nx = a.nx + t * (b.nx - a.nx);
  r.ny = a.ny + t * (b.ny - a.ny);
  r.nz = a.nz + t * (b.nz - a.nz);
  r.s = a.s + t * (b.s - a.s);
  r.theta = a.theta + t * (b.theta - a.theta);
  r.u = r.v = 0.0;
  return r;
}

/// Separable Gaussian blur of an interleaved H x W x 3 buffer in place. Edge pixels are
/// replicated: the optics image the scene beyond the border too, and the edge is the closest
/// stand-in for it.
void gaussian_blur(std::vector<double>& image, int64_t H, int64_t W, double sigma) {
  const int64_t radius = std::max<int64_t>(1, static_cast<int64_t>(std::ceil(kBlurReach * sigma)));
  std::vector<double> weight(static_cast<size_t>(2 * radius + 1));
  double total = 0.0;
  for (int64_t k = -radius; k <= radius; ++k) {
    weight[static_cast<size_t>(k + radius)] = std::exp(-0.5 * k * k / (sigma * sigma));
    total += weight[static_cast<size_t>(k + radius)];
  }
  for (auto& w : weight) w /= total;
  std::vector<double> tmp(image.size());
  // Rows into tmp.
  for (int64_t y = 0; y < H; ++y) {
    const double* row = &image[static_cast<size_t>(y * W * 3)];
    double* dst = &tmp[static_cast<size_t>(y * W * 3)];
    for (int64_t x = 0; x < W; ++x) {
      double acc[3] = {0.0, 0.0, 0.0};
      for (int64_t k = -radius; k <= radius; ++k) {
        const double* q = row + std::clamp<int64_t>(x + k, 0, W - 1) * 3;
        const double w = weight[static_cast<size_t>(k + radius)];
        acc[0] += w * q[0];
        acc[1] += w * q[1];
        acc[2] += w * q[2];
      }
      dst[x * 3] = acc[0];
      dst[x * 3 + 1] = acc[1];
      dst[x * 3 + 2] = acc[2];
    }
  }
  // Columns back into image, a whole row at a time (contiguous reads).
  const int64_t row_len = W * 3;
  for (int64_t y = 0; y < H; ++y) {
    double* dst = &image[static_cast<size_t>(y * row_len)];
    std::fill(dst, dst + row_len, 0.0);
    for (int64_t k = -radius; k <= radius; ++k) {
      const double* src = &tmp[static_cast<size_t>(std::clamp<int64_t>(y + k, 0, H - 1) * row_len)];
      const double w = weight[static_cast<size_t>(k + radius)];
      for (int64_t i = 0; i < row_len; ++i) dst[i] += w * src[i];
    }
  }
}

/// The automatic-exposure gain for a linear H x W x 3 frame (AutoExposureOptions).
double auto_exposure_gain(const std::vector<double>& linear, const AutoExposureOptions& ae) {
  const size_t n = linear.size() / 3;
  if (n == 0) return 1.0;
  double statistic = 0.0;
  if (ae.mode == AutoExposureMode::kMean) {
    double sum = 0.0;
    for (size_t i = 0; i < n; ++i) {
      sum += kLumaR * linear[3 * i] + kLumaG * linear[3 * i + 1] + kLumaB * linear[3 * i + 2];
    }
    statistic = sum / static_cast<double>(n);
  } else {
    std::vector<double> luma(n);
    for (size_t i = 0; i < n; ++i) {
      luma[i] = kLumaR * linear[3 * i] + kLumaG * linear[3 * i + 1] + kLumaB * linear[3 * i + 2];
    }
    const auto k = static_cast<size_t>(std::floor(ae.percentile * static_cast<double>(n - 1)));
    std::nth_element(luma.begin(), luma.begin() + static_cast<std::ptrdiff_t>(k), luma.end());
    statistic = luma[k];
  }
  if (!(statistic > 0.0)) return ae.max_gain;
  return std::clamp(ae.target / statistic, ae.min_gain, ae.max_gain);
}

// Exposure: the optics' blur, then the gain of the auto exposure (1 without it), both on the
// linear radiance of the whole frame before any value is encoded.
double expose(std::vector<double>& linear, const ColonRenderOptions& ro) {
  if (ro.blur_sigma_px > 0.0) gaussian_blur(linear, ro.height, ro.width, ro.blur_sigma_px);
  return ro.auto_exposure.mode == AutoExposureMode::kNone ? 1.0 : auto_exposure_gain(linear, ro.auto_exposure);
}

// Encoding: gamma and 8-bit quantisation of linear * gain into rgb, with the sensor's noise drawn
// per value from noise_seed.
void encode(const std::vector<double>& linear, double gain, const ColonRenderOptions& ro, uint64_t noise_seed,
            std::vector<uint8_t>& rgb) {
  const double inv_gamma = 1.0 / ro.gamma;
  // Without noise, 8-bit codes come from thresholds in linear space: code k is the number of
  // thresholds ((k - 0.5) / 255)^gamma at or below the value, i.e. round(255 * v^(1/gamma)).
  // A table of the code at the start of each of kCodeBins bins of [0, 1] leaves at most a few
  // threshold comparisons per value (the first bins span several dark codes).
  std::array<double, 256> code_threshold;
  for (int k = 1; k <= 255; ++k) code_threshold[k - 1] = std::pow((k - 0.5) / 255.0, ro.gamma);
  code_threshold[255] = std::numeric_limits<double>::infinity();
  std::vector<uint8_t> code_at_bin(kCodeBins + 1);
  for (int i = 0, k = 0; i <= kCodeBins; ++i) {
    while (k < 255 && code_threshold[k] <= static_cast<double>(i) / kCodeBins) ++k;
    code_at_bin[i] = static_cast<uint8_t>(k);
  }
  for (size_t i = 0; i < linear.size(); ++i) {
    const double v = linear[i] * gain;
    int code;
    if (ro.sensor_noise > 0.0) {
      Rng noise(mix_seed(noise_seed, i));
      const double g = std::pow(std::clamp(v, 0.0, 1.0), inv_gamma) + ro.sensor_noise * noise.normal();
      code = static_cast<int>(std::clamp(g, 0.0, 1.0) * 255.0 + 0.5);
    } else {
      const double c = std::clamp(v, 0.0, 1.0);
      code = code_at_bin[static_cast<size_t>(c * kCodeBins)];
      while (c >= code_threshold[code]) ++code;
    }
    rgb[i] = static_cast<uint8_t>(code);
  }
}

}  // namespace

const char* texture_name(TissueTexture texture) {
  switch (texture) {
    case TissueTexture::kMottled:
      return "mottled";
    case TissueTexture::kVascular:
      return "vascular";
    case TissueTexture::kSmooth:
      return "smooth";
    case TissueTexture::kGranular:
      return "granular";
  }
  return "?";
}

std::array<double, 3> tissue_albedo_rgb(TissueColour colour) {
  switch (colour) {
    case TissueColour::kPink:
      return {0.85, 0.22, 0.13};
    case TissueColour::kPale:
      return {0.80, 0.42, 0.34};
    case TissueColour::kDeepRed:
      return {0.70, 0.10, 0.07};
    case TissueColour::kYellowish:
      return {0.80, 0.52, 0.20};
  }
  return {0.85, 0.22, 0.13};
}

const char* colour_name(TissueColour colour) {
  switch (colour) {
    case TissueColour::kPink:
      return "pink";
    case TissueColour::kPale:
      return "pale";
    case TissueColour::kDeepRed:
      return "deep_red";
    case TissueColour::kYellowish:
      return "yellowish";
  }
  return "?";
}

const char* auto_exposure_name(AutoExposureMode mode) {
  switch (mode) {
    case AutoExposureMode::kNone:
      return "none";
    case AutoExposureMode::kMean:
      return "mean";
    case AutoExposureMode::kPercentile:
      return "percentile";
  }
  return "?";
}

void ColonSceneOptions::validate() const {
  const char* w = "ColonSceneOptions";
  require(radius_mm > 0.0, w, "radius_mm must be positive");
  require(mesh_step_mm > 0.0 && mesh_step_mm <= radius_mm, w,
          "mesh_step_mm must be in (0, radius_mm]");
  require(length_mm >= 10.0 * mesh_step_mm, w, "length_mm must be at least 10 mesh steps");
  require(mesh_segments >= 8 && mesh_segments <= 4096, w, "mesh_segments must be in [8, 4096]");
  require(curvature_per_mm >= 0.0 && bend_wavelength_mm > 0.0, w,
          "curvature_per_mm must be >= 0 and bend_wavelength_mm > 0");
  require(radius_variation >= 0.0 && radius_variation < 0.5 && radius_wavelength_mm > 0.0, w,
          "radius_variation must be in [0, 0.5) and radius_wavelength_mm > 0");
  require(fold_spacing_mm > 0.0 && fold_spacing_jitter >= 0.0 && fold_spacing_jitter < 1.0, w,
          "fold_spacing_mm must be positive and fold_spacing_jitter in [0, 1)");
  require(fold_height >= 0.0 && fold_height_jitter >= 0.0 && fold_height_jitter < 1.0, w,
          "fold_height must be >= 0 and fold_height_jitter in [0, 1)");
  require(fold_width_mm > 0.0 && fold_lobes >= 0 && fold_lobe_contrast >= 0.0 &&
              fold_lobe_contrast <= 1.0 && fold_tilt >= 0.0,
          w, "fold_width_mm > 0, fold_lobes >= 0, fold_lobe_contrast in [0, 1], fold_tilt >= 0");
  require(wall_noise_mm >= 0.0 && wall_noise_mm < 0.5 * radius_mm && wall_noise_scale_mm > 0.0, w,
          "wall_noise_mm must be in [0, radius/2) and wall_noise_scale_mm > 0");
  require(flattening >= 0.0 && flattening < kMaxFlattening, w, "flattening must be in [0, 0.5)");
  require(collapse >= 0.0 && collapse < kMaxCollapse, w, "collapse must be in [0, 0.7)");
  require(shape_wavelength_mm > 0.0, w, "shape_wavelength_mm must be positive");
  require(bulges_per_100mm >= 0.0 && bulge_height_mm >= 0.0 && bulge_height_mm < 0.5 * radius_mm &&
              bulge_width_mm > 0.0,
          w, "bulges_per_100mm must be >= 0, bulge_height_mm in [0, radius/2) and bulge_width_mm > 0");
  const double max_radius = radius_mm * (1.0 + radius_variation) * (1.0 + flattening) + wall_noise_mm;
  require(std::sqrt(2.0) * curvature_per_mm * max_radius < kMaxCurvatureRadius, w,
          "curvature_per_mm too high for the radius: the wall would fold onto itself");
  for (double a : albedo_rgb) require(a >= 0.0 && a <= 1.0, w, "albedo_rgb must be in [0, 1]");
  require(mottle_contrast >= 0.0 && mottle_contrast < 1.0 && mottle_scale_mm > 0.0, w,
          "mottle_contrast must be in [0, 1) and mottle_scale_mm > 0");
  require(bump_slope >= 0.0 && bump_scale_mm > 0.0, w, "bump_slope must be >= 0 and bump_scale_mm > 0");
  require(vessel_contrast >= 0.0 && vessel_contrast <= 1.0 && vessel_scale_mm > 0.0 &&
              vessel_width > 0.0,
          w, "vessel_contrast must be in [0, 1], vessel_scale_mm and vessel_width > 0");
  for (double a : vessel_absorption_rgb) {
    require(a >= 0.0 && a <= 1.0, w, "vessel_absorption_rgb must be in [0, 1]");
  }
  require(granule_contrast >= 0.0 && granule_contrast < 1.0 && granule_scale_mm > 0.0, w,
          "granule_contrast must be in [0, 1) and granule_scale_mm > 0");
  require(texture == TissueTexture::kMottled || texture == TissueTexture::kVascular ||
              texture == TissueTexture::kSmooth || texture == TissueTexture::kGranular,
          w, "unknown texture");
}

Intrinsics ColonRenderOptions::resolved_intrinsics() const {
  return intrinsics ? *intrinsics : c3vd_camera().at_size(width, height);
}

void ColonRenderOptions::validate() const {
  const char* w = "ColonRenderOptions";
  require(height > 0 && width > 0 && height <= 8192 && width <= 8192, w,
          "height and width must be in [1, 8192]");
  const auto k = resolved_intrinsics();
  require(k.fx > 0.0 && k.fy > 0.0 && std::isfinite(k.cx) && std::isfinite(k.cy), w,
          "intrinsics need positive focal lengths");
  require(max_depth_mm > 0.0 && near_mm > 0.0 && near_mm < max_depth_mm && view_range_mm > 0.0, w,
          "need 0 < near_mm < max_depth_mm and view_range_mm > 0");
  require(exposure > 0.0 && reference_distance_mm > 0.0 && specular >= 0.0 && shininess >= 1.0 &&
              ambient >= 0.0 && vignetting_exponent >= 0.0 && gamma > 0.0 && sensor_noise >= 0.0,
          w, "light and sensor parameters must be non-negative (shininess >= 1, gamma > 0)");
  require(!lights.empty() && lights.size() <= kMaxLightGuides, w, "lights must hold 1 to 4 light guides");
  double total_strength = 0.0;
  for (const auto& l : lights) {
    const Vec3 p(l.position_mm), d(l.direction);
    require(std::isfinite(norm2(p)) && std::sqrt(norm2(p)) <= kMaxLightOffsetMm, w,
            "a light guide's position_mm must lie within 20 mm of the lens");
    require(std::isfinite(norm2(d)) && norm2(d) > 0.0, w, "a light guide's direction must be non-zero");
    require(l.strength >= 0.0 && std::isfinite(l.strength) && l.falloff_exponent >= 0.0 &&
                std::isfinite(l.falloff_exponent),
            w, "a light guide's strength and falloff_exponent must be finite and >= 0");
    total_strength += l.strength;
  }
  require(total_strength > 0.0, w, "the light guides' strengths must not all be 0");
  require(blur_sigma_px >= 0.0 && blur_sigma_px <= kMaxBlurSigmaPx, w, "blur_sigma_px must be in [0, 20]");
  const auto& ae = auto_exposure;
  require(ae.mode == AutoExposureMode::kNone || ae.mode == AutoExposureMode::kMean ||
              ae.mode == AutoExposureMode::kPercentile,
          w, "unknown auto_exposure.mode");
  require(ae.target > 0.0 && ae.percentile > 0.0 && ae.percentile < 1.0 && ae.min_gain > 0.0 &&
              ae.max_gain >= ae.min_gain && std::isfinite(ae.max_gain),
          w, "auto_exposure needs target > 0, percentile in (0, 1) and 0 < min_gain <= max_gain");
}

struct SyntheticColon::Impl {
  ColonSceneOptions o;
  uint64_t seed = 0;
  double ds = 0.0;
  int rings = 0;
  int cols = 0;  // mesh_segments + 1: the seam column is duplicated with theta = 2 pi
  std::vector<Vec3> c, t, n, b;
  SmoothCurve radius_curve;
  std::vector<Fold> folds;
  // Cross-section shape: orientations phi (flattening) and psi (collapse), collapse amount a(s).
  double flatten_phase0 = 0.0, collapse_phase0 = 0.0;
  SmoothCurve flatten_drift, collapse_drift, collapse_amount_curve;
  std::vector<Bulge> bulges;  // sorted by s
  NoiseField wall_noise, wall_noise_fine;
  NoiseField mottle, vessel_warp, vessel, vessel_fine, bump;
  NoiseField capillary, granule;  // kVascular, kGranular only
  std::vector<float> vertex_pos;     // rings * cols * 3, world mm
  std::vector<float> vertex_normal;  // rings * cols * 3, inward unit normal
  std::vector<double> column_theta;  // cols

  // The visible surface of one view: the mesh in camera coordinates, the triangles that cover a
  // pixel and, per pixel, the nearest one (-1: none) and its interpolated 1/z.
  struct ViewRaster {
    std::vector<CamVertex> verts;
    std::vector<std::array<int32_t, 3>> tris;
    std::vector<double> inv_z;
    std::vector<int32_t> tri_of_pixel;
  };
  // Geometry: the stretch of the tube in front of the camera, clipped at the near plane and
  // rasterised with a depth test. nullopt when no stretch of the tube is in view.
  std::optional<ViewRaster> rasterise(const CameraPose& pose, const ColonRenderOptions& ro, const Intrinsics& K) const;
  // Shading: the linear radiance on the sensor (H x W x 3, after vignetting) and the depth of every
  // covered pixel up to max_depth_mm (written into depth_mm).
  std::vector<double> shade(const ViewRaster& view, const ColonRenderOptions& ro, const Intrinsics& K,
                            std::vector<float>& depth_mm) const;

  double mean_radius(double s) const {
    return o.radius_mm * (1.0 + o.radius_variation * radius_curve(s));
  }

  double fold_fraction(double s, double theta) const {
    const double reach = kFoldReach * o.fold_width_mm + o.fold_tilt * o.radius_mm;
    auto it = std::lower_bound(folds.begin(), folds.end(), s - reach,
                               [](const Fold& f, double v) { return f.s < v; });
    double sum = 0.0;
    for (; it != folds.end() && it->s <= s + reach; ++it) {
      const double centre = it->s + it->tilt_mm * std::sin(theta - it->tilt_phase);
      const double d = (s - centre) / o.fold_width_mm;
      const double lobe =
          o.fold_lobes > 0
              ? 1.0 - o.fold_lobe_contrast *
                          (0.5 - 0.5 * std::cos(o.fold_lobes * (theta - it->lobe_phase)))
              : 1.0;
      sum += it->height * lobe * std::exp(-d * d);
    }
    return std::min(sum, kMaxFoldFraction);
  }

  bool shaped() const { return o.flattening > 0.0 || o.collapse > 0.0; }
  double flatten_phase(double s) const { return flatten_phase0 + kShapeDrift * flatten_drift(s); }
  double collapse_phase(double s) const { return collapse_phase0 + kShapeDrift * collapse_drift(s); }
  double collapse_amount(double s) const { return o.collapse * (0.5 + 0.5 * collapse_amount_curve(s)); }

  // shape(s, theta) of the header.
  double shape(double s, double theta) const {
    double f = 1.0;
    if (o.flattening > 0.0) f *= 1.0 + o.flattening * std::cos(2.0 * (theta - flatten_phase(s)));
    if (o.collapse > 0.0) {
      const double c = std::cos(theta - collapse_phase(s));
      if (c > 0.0) f *= 1.0 - collapse_amount(s) * c * c;
    }
    return f;
  }

  // The smallest shape() round the circumference, bounded from below: the camera's lateral room.
  double narrowest_shape(double s) const {
    return (1.0 - o.flattening) * (1.0 - 0.5 * collapse_amount(s));
  }

  // The lumen's centre at s: the centreline moved away from a collapsed side by half its sag.
  Vec3 lumen_centre(double s) const {
    const auto f = frame_at(s);
    const double psi = collapse_phase(s);
    const double shift = o.collapse > 0.0 ? 0.5 * collapse_amount(s) * mean_radius(s) : 0.0;
    return Vec3(f.point) - (Vec3(f.normal) * std::cos(psi) + Vec3(f.binormal) * std::sin(psi)) * shift;
  }

  double bulge_depth(double s, double theta) const {
    const double reach = kBulgeReach * o.bulge_width_mm;
    auto it = std::lower_bound(bulges.begin(), bulges.end(), s - reach,
                               [](const Bulge& b, double v) { return b.s < v; });
    const double inv_two_w2 = 0.5 / (o.bulge_width_mm * o.bulge_width_mm);
    double sum = 0.0;
    for (; it != bulges.end() && it->s <= s + reach; ++it) {
      const double ds = s - it->s;
      const double arc = o.radius_mm * std::remainder(theta - it->theta, kTwoPi);
      sum += it->height * std::exp(-(ds * ds + arc * arc) * inv_two_w2);
    }
    return sum;
  }

  double radius(double s, double theta) const {
    const double y = theta / kTwoPi;
    const double noise = 0.7 * wall_noise.eval(s / o.wall_noise_scale_mm, y) +
                         0.3 * wall_noise_fine.eval(2.0 * s / o.wall_noise_scale_mm, y);
    double base = mean_radius(s);
    if (shaped()) base *= shape(s, theta);
    double r = base * (1.0 - fold_fraction(s, theta)) + o.wall_noise_mm * noise;
    if (!bulges.empty()) r -= bulge_depth(s, theta);
    return r;
  }

  Vec3 point(int ring, double theta) const {
    const double r = radius(ring * ds, theta);
    return c[ring] + (n[ring] * std::cos(theta) + b[ring] * std::sin(theta)) * r;
  }

  void build_centreline(Rng& rng) {
    rings = static_cast<int>(std::ceil(o.length_mm / ds)) + 1;
    SmoothCurve k1(rng, o.bend_wavelength_mm), k2(rng, o.bend_wavelength_mm);
    c.resize(rings);
    t.resize(rings);
    n.resize(rings);
    b.resize(rings);
    c[0] = {0, 0, 0};
    t[0] = {0, 0, 1};
    n[0] = {1, 0, 0};
    b[0] = {0, 1, 0};
    // Bishop (rotation-minimising) frame: T' = k1 N + k2 B, N' = -k1 T, B' = -k2 T.
    for (int i = 0; i + 1 < rings; ++i) {
      const double sm = (i + 0.5) * ds;
      const double a1 = o.curvature_per_mm * k1(sm);
      const double a2 = o.curvature_per_mm * k2(sm);
      Vec3 tn = normalized(t[i] + (n[i] * a1 + b[i] * a2) * ds);
      Vec3 nn = n[i] - t[i] * (a1 * ds);
      nn = normalized(nn - tn * dot(nn, tn));
      t[i + 1] = tn;
      n[i + 1] = nn;
      b[i + 1] = cross(tn, nn);
      c[i + 1] = c[i] + (t[i] + tn) * (0.5 * ds);
    }
  }

  void build_folds(Rng& rng) {
    double s = o.fold_spacing_mm * rng.uniform(0.2, 1.0);
    while (s < o.length_mm + o.fold_spacing_mm) {
      Fold f;
      f.s = s;
      f.height = o.fold_height * (1.0 + o.fold_height_jitter * rng.uniform(-1.0, 1.0));
      f.lobe_phase = rng.uniform(0.0, kTwoPi);
      f.tilt_mm = o.fold_tilt * o.radius_mm * rng.uniform(-1.0, 1.0);
      f.tilt_phase = rng.uniform(0.0, kTwoPi);
      folds.push_back(f);
      s += o.fold_spacing_mm * (1.0 + o.fold_spacing_jitter * rng.uniform(-1.0, 1.0));
    }
  }

  void build_shape(Rng& rng) {
    flatten_phase0 = rng.uniform(0.0, kTwoPi);
    collapse_phase0 = rng.uniform(0.0, kTwoPi);
    flatten_drift = SmoothCurve(rng, o.shape_wavelength_mm);
    collapse_drift = SmoothCurve(rng, o.shape_wavelength_mm);
    collapse_amount_curve = SmoothCurve(rng, o.shape_wavelength_mm);
  }

  void build_bulges(Rng& rng) {
    if (!(o.bulges_per_100mm > 0.0) || !(o.bulge_height_mm > 0.0)) return;
    const double mean_gap = 100.0 / o.bulges_per_100mm;
    // Exponential gaps: bulge centres form a Poisson process along the tube.
    double s = -mean_gap * std::log(1.0 - rng.uniform());
    while (s < o.length_mm + kBulgeReach * o.bulge_width_mm) {
      Bulge b;
      b.s = s;
      b.theta = rng.uniform(0.0, kTwoPi);
      b.height = o.bulge_height_mm * rng.uniform(0.5, 1.0);
      bulges.push_back(b);
      s += -mean_gap * std::log(1.0 - rng.uniform());
    }
  }

  void build_textures() {
    const double circumference = kTwoPi * o.radius_mm;
    auto field = [&](double scale_mm, uint64_t stream) {
      const int x_cells = static_cast<int>(std::ceil(o.length_mm / scale_mm)) + 2;
      const int period = std::max(3, static_cast<int>(std::lround(circumference / scale_mm)));
      return NoiseField(x_cells, period, mix_seed(seed, stream));
    };
    wall_noise = field(o.wall_noise_scale_mm, kWallNoiseStream * 100 + 0);
    wall_noise_fine = field(0.5 * o.wall_noise_scale_mm, kWallNoiseStream * 100 + 1);
    mottle = field(o.mottle_scale_mm, kTextureStream * 100 + 0);
    vessel_warp = field(2.0 * o.vessel_scale_mm, kTextureStream * 100 + 2);
    vessel = field(o.vessel_scale_mm, kTextureStream * 100 + 3);
    vessel_fine = field(0.4 * o.vessel_scale_mm, kTextureStream * 100 + 4);
    bump = field(o.bump_scale_mm, kTextureStream * 100 + 5);
    if (o.texture == TissueTexture::kVascular) {
      capillary = field(kCapillaryScale * o.vessel_scale_mm, kTextureStream * 100 + 6);
    }
    if (o.texture == TissueTexture::kGranular) granule = field(o.granule_scale_mm, kTextureStream * 100 + 7);
  }

  void build_mesh() {
    const int m = o.mesh_segments;
    cols = m + 1;
    column_theta.resize(cols);
    for (int j = 0; j < cols; ++j) column_theta[j] = kTwoPi * j / m;
    std::vector<Vec3> p(static_cast<size_t>(rings) * cols);
    for (int i = 0; i < rings; ++i) {
      for (int j = 0; j < m; ++j) p[static_cast<size_t>(i) * cols + j] = point(i, column_theta[j]);
      p[static_cast<size_t>(i) * cols + m] = p[static_cast<size_t>(i) * cols];
    }
    vertex_pos.resize(p.size() * 3);
    vertex_normal.resize(p.size() * 3);
    for (int i = 0; i < rings; ++i) {
      const int ip = std::min(i + 1, rings - 1), im = std::max(i - 1, 0);
      for (int j = 0; j < cols; ++j) {
        const int jp = (j + 1) % m, jm = (j + m - 1) % m;
        const Vec3 ds_dir = p[static_cast<size_t>(ip) * cols + j] - p[static_cast<size_t>(im) * cols + j];
        const Vec3 dt_dir = p[static_cast<size_t>(i) * cols + jp] - p[static_cast<size_t>(i) * cols + jm];
        // d/ds x d/dtheta points into the lumen for this parameterisation.
        const Vec3 nrm = normalized(cross(ds_dir, dt_dir));
        const size_t k = (static_cast<size_t>(i) * cols + j) * 3;
        const Vec3& q = p[static_cast<size_t>(i) * cols + j];
        vertex_pos[k] = static_cast<float>(q.x);
        vertex_pos[k + 1] = static_cast<float>(q.y);
        vertex_pos[k + 2] = static_cast<float>(q.z);
        vertex_normal[k] = static_cast<float>(nrm.x);
        vertex_normal[k + 1] = static_cast<float>(nrm.y);
        vertex_normal[k + 2] = static_cast<float>(nrm.z);
      }
    }
  }

  // Linear albedo of the mucosa at texture coordinates (s, theta); `relief` is the fine height
  // field's value there (its gradient tilts the normal), which also darkens the albedo slightly.
  Vec3 albedo(double s, double theta, double relief) const {
    const double y = theta / kTwoPi;
    const double mot = 0.65 * mottle.eval(s / o.mottle_scale_mm, y) + 0.35 * relief;
    double base = 1.0, loss = 0.0;
    if (o.texture == TissueTexture::kSmooth) {
      base = 1.0 + kSmoothMottle * o.mottle_contrast * mot;
    } else {
      // Domain warping bends the iso-lines into vessel-like curves.
      const double wx = vessel_warp.eval(s / (2.0 * o.vessel_scale_mm), y);
      const double wy = vessel_warp.eval(s / (2.0 * o.vessel_scale_mm) + 37.0, y + 0.5);
      const double big = vessel.eval(s / o.vessel_scale_mm + 0.8 * wx, y + 0.8 * wy / vessel.period());
      const double small =
          vessel_fine.eval(s / (0.4 * o.vessel_scale_mm) + 0.6 * wy, y + 0.6 * wx / vessel_fine.period());
      if (o.texture == TissueTexture::kVascular) {
        const double cap = capillary.eval(s / (kCapillaryScale * o.vessel_scale_mm) + 0.5 * wx,
                                          y + 0.5 * wy / capillary.period());
        const double w2 = kVascularWidth * kVascularWidth * o.vessel_width * o.vessel_width;
        const double v = std::max({std::exp(-big * big / w2), std::exp(-small * small / w2),
                                   kCapillaryWeight * std::exp(-cap * cap / w2)});
        base = 1.0 + kVascularMottle * o.mottle_contrast * mot;
        loss = std::min(1.0, kVascularContrast * o.vessel_contrast * v);
      } else {
        const double w2 = o.vessel_width * o.vessel_width;
        const double v = std::max(std::exp(-big * big / w2), 0.5 * std::exp(-small * small / w2));
        base = 1.0 + o.mottle_contrast * mot;
        loss = o.vessel_contrast * v;
        if (o.texture == TissueTexture::kGranular) {
          // The square root sharpens the smooth noise into granules with steep edges.
          const double g = granule.eval(s / o.granule_scale_mm, y);
          base += o.granule_contrast * std::copysign(std::sqrt(std::abs(g)), g);
          loss *= kGranularVessels;
        }
      }
    }
    const auto& a = o.vessel_absorption_rgb;
    return {std::clamp(o.albedo_rgb[0] * base * (1.0 - a[0] * loss), 0.0, 1.0),
            std::clamp(o.albedo_rgb[1] * base * (1.0 - a[1] * loss), 0.0, 1.0),
            std::clamp(o.albedo_rgb[2] * base * (1.0 - a[2] * loss), 0.0, 1.0)};
  }

  double nearest_s(const Vec3& q) const {
    int best = 0;
    double best_d = std::numeric_limits<double>::max();
    for (int i = 0; i < rings; ++i) {
      const double d = norm2(c[i] - q);
      if (d < best_d) {
        best_d = d;
        best = i;
      }
    }
    return best * ds;
  }

  CentrelineFrame frame_at(double s) const {
    s = std::clamp(s, 0.0, (rings - 1) * ds);
    const int i = std::min(static_cast<int>(s / ds), rings - 2);
    const double f = s / ds - i;
    const Vec3 p = c[i] + (c[i + 1] - c[i]) * f;
    const Vec3 tt = normalized(t[i] + (t[i + 1] - t[i]) * f);
    Vec3 nn = n[i] + (n[i + 1] - n[i]) * f;
    nn = normalized(nn - tt * dot(nn, tt));
    const Vec3 bb = cross(tt, nn);
    return {p.array(), tt.array(), nn.array(), bb.array()};
  }
};

SyntheticColon::SyntheticColon(const ColonSceneOptions& options, uint64_t seed)
    : impl_(std::make_unique<Impl>()) {
  options.validate();
  auto& m = *impl_;
  m.o = options;
  m.seed = seed;
  m.ds = options.mesh_step_mm;
  Rng centreline_rng(mix_seed(seed, kCentrelineStream));
  m.build_centreline(centreline_rng);
  Rng radius_rng(mix_seed(seed, kRadiusStream));
  m.radius_curve = SmoothCurve(radius_rng, options.radius_wavelength_mm);
  Rng fold_rng(mix_seed(seed, kFoldStream));
  m.build_folds(fold_rng);
  Rng shape_rng(mix_seed(seed, kShapeStream));
  m.build_shape(shape_rng);
  Rng bulge_rng(mix_seed(seed, kBulgeStream));
  m.build_bulges(bulge_rng);
  m.build_textures();
  m.build_mesh();
}

SyntheticColon::~SyntheticColon() = default;
SyntheticColon::SyntheticColon(SyntheticColon&&) noexcept = default;
SyntheticColon& SyntheticColon::operator=(SyntheticColon&&) noexcept = default;

const ColonSceneOptions& SyntheticColon::options() const { return impl_->o; }
uint64_t SyntheticColon::seed() const { return impl_->seed; }

CentrelineFrame SyntheticColon::centreline(double s_mm) const { return impl_->frame_at(s_mm); }

double SyntheticColon::radius_mm(double s_mm, double theta) const {
  return impl_->radius(s_mm, theta);
}

std::array<double, 3> SyntheticColon::surface_point(double s_mm, double theta) const {
  const auto f = impl_->frame_at(s_mm);
  const double r = impl_->radius(s_mm, theta);
  const Vec3 p = Vec3(f.point) + (Vec3(f.normal) * std::cos(theta) + Vec3(f.binormal) * std::sin(theta)) * r;
  return p.array();
}

std::array<double, 3> SyntheticColon::albedo_rgb(double s_mm, double theta) const {
  const auto& m = *impl_;
  const double relief = m.bump.eval(s_mm / m.o.bump_scale_mm, theta / kTwoPi);
  return m.albedo(s_mm, theta, relief).array();
}

CameraPose SyntheticColon::camera_pose(const CameraPathOptions& path, double s) const {
  const auto& m = *impl_;
  Rng rng(mix_seed(mix_seed(m.seed, kPathStream), path.seed));
  const SmoothCurve off_n(rng, path.wavelength_mm), off_b(rng, path.wavelength_mm);
  const SmoothCurve yaw(rng, path.wavelength_mm), pitch(rng, path.wavelength_mm);
  const SmoothCurve roll(rng, 2.0 * path.wavelength_mm);
  const double roll0 = rng.uniform(-M_PI, M_PI);

  const auto f = m.frame_at(s);
  double offset = path.lateral_offset * m.o.radius_mm;
  Vec3 centre(f.point), aim(m.frame_at(s + path.look_ahead_mm).point);
  if (m.shaped()) {
    offset *= m.narrowest_shape(s);
    centre = m.lumen_centre(s);
    aim = m.lumen_centre(s + path.look_ahead_mm);
  }
  const Vec3 pos = centre + Vec3(f.normal) * (offset * off_n(s)) + Vec3(f.binormal) * (offset * off_b(s));
  Vec3 z = normalized(aim - pos);
  Vec3 x = normalized(Vec3(f.binormal) - z * dot(Vec3(f.binormal), z));
  Vec3 y = cross(z, x);
  const double deg = M_PI / 180.0;
  z = normalized(z + x * std::tan(path.wobble_deg * deg * yaw(s)) +
                 y * std::tan(path.wobble_deg * deg * pitch(s)));
  x = normalized(x - z * dot(x, z));
  y = cross(z, x);
  const double r = roll0 + path.roll_wobble_deg * deg * roll(s);
  const Vec3 xr = x * std::cos(r) + y * std::sin(r);
  const Vec3 yr = cross(z, xr);

  CameraPose pose;
  pose.rotation = {xr.x, yr.x, z.x, xr.y, yr.y, z.y, xr.z, yr.z, z.z};
  pose.position_mm = pos.array();
  return pose;
}

CameraPose SyntheticColon::path_pose(const CameraPathOptions& path, int64_t frame) const {
  return camera_pose(path, path.start_mm + static_cast<double>(frame) * path.step_mm);
}

double SyntheticColon::max_camera_s(const ColonRenderOptions& render) const {
  return impl_->o.length_mm - render.view_range_mm;
}

std::optional<SyntheticColon::Impl::ViewRaster> SyntheticColon::Impl::rasterise(const CameraPose& pose,
                                                                                const ColonRenderOptions& ro,
                                                                                const Intrinsics& K) const {
  const auto& m = *this;
  const int64_t H = ro.height, W = ro.width;
  const double near = ro.near_mm;
  // Camera point = R^T (world - position).
  const auto& R = pose.rotation;
  const Vec3 cam(pose.position_mm);
  const double s_cam = m.nearest_s(cam);
  const int i0 = std::max(0, static_cast<int>(std::floor((s_cam - 2.0 * m.o.radius_mm) / m.ds)));
  const int i1 = std::min(m.rings - 1, static_cast<int>(std::ceil((s_cam + ro.view_range_mm) / m.ds)));
  if (i1 <= i0) return std::nullopt;
  ViewRaster view;
  auto& verts = view.verts;
  auto& inv_z = view.inv_z;
  auto& tri_of_pixel = view.tri_of_pixel;
  auto& tris = view.tris;

  verts.reserve(static_cast<size_t>(i1 - i0 + 1) * m.cols + 1024);
  for (int i = i0; i <= i1; ++i) {
    for (int j = 0; j < m.cols; ++j) {
      const size_t k = (static_cast<size_t>(i) * m.cols + j) * 3;
      const double px = m.vertex_pos[k] - cam.x, py = m.vertex_pos[k + 1] - cam.y,
                   pz = m.vertex_pos[k + 2] - cam.z;
      const double nx = m.vertex_normal[k], ny = m.vertex_normal[k + 1], nz = m.vertex_normal[k + 2];
      CamVertex v;
      v.x = R[0] * px + R[3] * py + R[6] * pz;
      v.y = R[1] * px + R[4] * py + R[7] * pz;
      v.z = R[2] * px + R[5] * py + R[8] * pz;
      v.nx = R[0] * nx + R[3] * ny + R[6] * nz;
      v.ny = R[1] * nx + R[4] * ny + R[7] * nz;
      v.nz = R[2] * nx + R[5] * ny + R[8] * nz;
      v.s = i * m.ds;
      v.theta = m.column_theta[j];
      if (v.z >= near) {
        v.u = K.fx * v.x / v.z + K.cx;
        v.v = K.fy * v.y / v.z + K.cy;
      } else {
        v.u = v.v = 0.0;
      }
      verts.push_back(v);
    }
  }

  inv_z.assign(static_cast<size_t>(H * W), 0.0);
  tri_of_pixel.assign(static_cast<size_t>(H * W), -1);
  tris.reserve(static_cast<size_t>(i1 - i0) * m.o.mesh_segments);
  // Inclusive edge test with a small tolerance: a pixel centre on an edge shared by two
  // triangles is never missed by both.
  constexpr double kEdgeTolerance = 1e-7;

  auto fill_triangle = [&](int32_t ia, int32_t ib, int32_t ic) {
    const CamVertex* a = &verts[ia];
    const CamVertex* b = &verts[ib];
    const CamVertex* c = &verts[ic];
    double area = (b->u - a->u) * (c->v - a->v) - (b->v - a->v) * (c->u - a->u);
    if (area < 0.0) {
      std::swap(b, c);
      area = -area;
    }
    if (!(area > 1e-12)) return;
    const double umin = std::min({a->u, b->u, c->u}), umax = std::max({a->u, b->u, c->u});
    const double vmin = std::min({a->v, b->v, c->v}), vmax = std::max({a->v, b->v, c->v});
    const int64_t x0 = std::max<int64_t>(0, static_cast<int64_t>(std::ceil(umin)));
    const int64_t x1 = std::min<int64_t>(W - 1, static_cast<int64_t>(std::floor(umax)));
    const int64_t y0 = std::max<int64_t>(0, static_cast<int64_t>(std::ceil(vmin)));
    const int64_t y1 = std::min<int64_t>(H - 1, static_cast<int64_t>(std::floor(vmax)));
    if (x0 > x1 || y0 > y1) return;
    const int32_t id = static_cast<int32_t>(tris.size());
    tris.push_back({ia, ib, ic});
    // w_a(p) = edge(b, c, p), etc.; each is linear in the pixel coordinates.
    // Per-column increments of the three edge functions.
    const double ax = b->v - c->v, bx = c->v - a->v, cx = a->v - b->v;
    const double inv_area = 1.0 / area;
    const double iza = inv_area / a->z, izb = inv_area / b->z, izc = inv_area / c->z;
    const double tol = -kEdgeTolerance * area;
    for (int64_t y = y0; y <= y1; ++y) {
      double wa = (c->u - b->u) * (y - b->v) - (c->v - b->v) * (x0 - b->u);
      double wb = (a->u - c->u) * (y - c->v) - (a->v - c->v) * (x0 - c->u);
      double wc = (b->u - a->u) * (y - a->v) - (b->v - a->v) * (x0 - a->u);
      double* zrow = &inv_z[static_cast<size_t>(y * W)];
      int32_t* trow = &tri_of_pixel[static_cast<size_t>(y * W)];
      for (int64_t x = x0; x <= x1; ++x) {
        if (wa >= tol && wb >= tol && wc >= tol) {
          const double iz = wa * iza + wb * izb + wc * izc;
          if (iz > zrow[x]) {
            zrow[x] = iz;
            trow[x] = id;
          }
        }
        wa += ax;
        wb += bx;
        wc += cx;
      }
    }
  };

  auto add_projected = [&](const CamVertex& v) {
    CamVertex p = v;
    p.u = K.fx * p.x / p.z + K.cx;
    p.v = K.fy * p.y / p.z + K.cy;
    verts.push_back(p);
    return static_cast<int32_t>(verts.size() - 1);
  };

  auto submit = [&](int32_t ia, int32_t ib, int32_t ic) {
    const CamVertex& a = verts[ia];
    const CamVertex& b = verts[ib];
    const CamVertex& c = verts[ic];
    // Back faces (camera behind the wall's inner side) are hidden by the closed tube.
    const double e1x = b.x - a.x, e1y = b.y - a.y, e1z = b.z - a.z;
    const double e2x = c.x - a.x, e2y = c.y - a.y, e2z = c.z - a.z;
    const double fnx = e1y * e2z - e1z * e2y, fny = e1z * e2x - e1x * e2z, fnz = e1x * e2y - e1y * e2x;
    if (a.x * fnx + a.y * fny + a.z * fnz >= 0.0) return;
    const int inside = (a.z >= near) + (b.z >= near) + (c.z >= near);
    if (inside == 0) return;
    if (inside == 3) {
      fill_triangle(ia, ib, ic);
      return;
    }
    // Clip against z = near (Sutherland-Hodgman on one plane), then fan-triangulate.
    const int32_t in_ids[3] = {ia, ib, ic};
    int32_t poly[4];
    int count = 0;
    for (int k = 0; k < 3; ++k) {
      const CamVertex p = verts[in_ids[k]];
      const CamVertex q = verts[in_ids[(k + 1) % 3]];
      const bool pin = p.z >= near, qin = q.z >= near;
      if (pin) poly[count++] = in_ids[k];
      if (pin != qin) poly[count++] = add_projected(lerp(p, q, (near - p.z) / (q.z - p.z)));
    }
    for (int k = 1; k + 1 < count; ++k) fill_triangle(poly[0], poly[k], poly[k + 1]);
  };

  const int cols = m.cols;
  for (int i = i0; i < i1; ++i) {
    for (int j = 0; j < m.o.mesh_segments; ++j) {
      const int32_t v00 = (i - i0) * cols + j, v10 = v00 + cols, v01 = v00 + 1, v11 = v10 + 1;
      submit(v00, v10, v01);
      submit(v10, v11, v01);
    }
  }

  return view;
}

std::vector<double> SyntheticColon::Impl::shade(const ViewRaster& view, const ColonRenderOptions& ro, const Intrinsics& K,
                                                std::vector<float>& depth_mm) const {
  const auto& m = *this;
  const int64_t H = ro.height, W = ro.width;
  // Exact ray-plane intersection with the visible triangle of each pixel.
  const double spec_floor = ro.specular > 0.0 ? std::pow(kSpecularCutoff / ro.specular, 1.0 / ro.shininess) : 2.0;
  const double dref2 = ro.reference_distance_mm * ro.reference_distance_mm;
  // Light guides in the camera frame, with their power (exposure * strength).
  struct Light {
    Vec3 position, axis;
    double power, falloff;
  };
  std::vector<Light> lights;
  double total_power = 0.0;
  for (const auto& g : ro.lights) {
    lights.push_back({Vec3(g.position_mm), normalized(Vec3(g.direction)), ro.exposure * g.strength,
                      g.falloff_exponent});
    total_power += lights.back().power;
  }
  // One isotropic light at the lens: l = h = the direction to the camera, the cheap path.
  const bool co_located = lights.size() == 1 && norm2(lights[0].position) == 0.0 && lights[0].falloff == 0.0;
  // Rays that leave the rendered stretch of tube see the dim far lumen, not black.
  const double far_fall = total_power * dref2 / (ro.view_range_mm * ro.view_range_mm);
  const double background[3] = {far_fall * m.o.albedo_rgb[0], far_fall * m.o.albedo_rgb[1],
                                far_fall * m.o.albedo_rgb[2]};
  const double half_vignetting = 0.5 * ro.vignetting_exponent;
  const bool integer_vignetting = half_vignetting == std::floor(half_vignetting) && half_vignetting <= 8.0;
  // Linear radiance on the sensor (after vignetting), H x W x 3: blur and exposure act on all of
  // it before the values are encoded.
  std::vector<double> linear(static_cast<size_t>(H * W * 3));
  for (int64_t y = 0; y < H; ++y) {
    for (int64_t x = 0; x < W; ++x) {
      const size_t pix = static_cast<size_t>(y * W + x);
      const int32_t id = view.tri_of_pixel[pix];
      const double xn = (x - K.cx) / K.fx, yn = (y - K.cy) / K.fy;
      double lin[3] = {background[0], background[1], background[2]};
      if (id >= 0) {
        const auto& tri = view.tris[id];
        const CamVertex& a = view.verts[tri[0]];
        const CamVertex& b = view.verts[tri[1]];
        const CamVertex& c = view.verts[tri[2]];
        const Vec3 pa(a.x, a.y, a.z), e1 = Vec3(b.x, b.y, b.z) - pa, e2 = Vec3(c.x, c.y, c.z) - pa;
        const Vec3 fn = cross(e1, e2);
        const double fn2 = norm2(fn);
        const Vec3 d(xn, yn, 1.0);
        const double denom = dot(fn, d);
        // A ray in the triangle's plane (grazing) falls back to the rasteriser's depth.
        const double z = std::abs(denom) > 1e-12 * std::sqrt(fn2) ? dot(fn, pa) / denom : 1.0 / view.inv_z[pix];
        const Vec3 p = d * z;
        double lb = dot(cross(p - pa, e2), fn) / fn2;
        double lc = dot(cross(e1, p - pa), fn) / fn2;
        lb = std::clamp(lb, 0.0, 1.0);
        lc = std::clamp(lc, 0.0, 1.0 - lb);
        const double la = 1.0 - lb - lc;
        Vec3 nrm = normalized(Vec3(a.nx, a.ny, a.nz) * la + Vec3(b.nx, b.ny, b.nz) * lb +
                              Vec3(c.nx, c.ny, c.nz) * lc);
        const double s = a.s * la + b.s * lb + c.s * lc;
        const double theta = a.theta * la + b.theta * lb + c.theta * lc;
        // Micro-relief: tilt the normal against the gradient of a fine height field, taken
        // along the surface's s and theta directions (from the triangle's texture coordinates).
        double gs, gt;
        const double relief = m.bump.eval_grad(s / m.o.bump_scale_mm, theta / kTwoPi, gs, gt);
        if (m.o.bump_slope > 0.0) {
          const double ds1 = b.s - a.s, dt1 = b.theta - a.theta, ds2 = c.s - a.s, dt2 = c.theta - a.theta;
          const double det = ds1 * dt2 - ds2 * dt1;
          if (std::abs(det) > 1e-12) {
            const Vec3 dp_ds = (e1 * dt2 - e2 * dt1) * (1.0 / det);
            const Vec3 dp_dt = (e2 * ds1 - e1 * ds2) * (1.0 / det);
            // Height gradient per mm along the two directions.
            const double hs = gs / m.o.bump_scale_mm, ht = gt / (kTwoPi * m.o.radius_mm);
            const Vec3 ts = normalized(dp_ds), tt = normalized(dp_dt);
            nrm = normalized(nrm - (ts * hs + tt * ht) * (m.o.bump_slope * m.o.bump_scale_mm));
          }
        }
        const double r2 = norm2(p);
        const Vec3 alb = m.albedo(s, theta, relief);
        const double al[3] = {alb.x, alb.y, alb.z};
        if (co_located) {
          const double ndotl = std::max(0.0, -dot(nrm, p) / std::sqrt(r2));
          const double spec = ndotl > spec_floor ? ro.specular * std::pow(ndotl, ro.shininess) : 0.0;
          const double fall = lights[0].power * dref2 / r2;
          for (int ch = 0; ch < 3; ++ch) lin[ch] = fall * (al[ch] * ndotl + spec) + ro.ambient * al[ch];
        } else {
          const Vec3 to_camera = p * (-1.0 / std::sqrt(r2));
          double diffuse = 0.0, specular = 0.0;  // summed over the lights, with their fall-off
          for (const auto& light : lights) {
            const Vec3 to_light = light.position - p;
            const double d2 = norm2(to_light);
            const Vec3 l = to_light * (1.0 / std::sqrt(d2));
            const double ndotl = dot(nrm, l);
            if (!(ndotl > 0.0)) continue;
            double cone = 1.0;
            if (light.falloff > 0.0) {
              const double c = -dot(l, light.axis);
              if (!(c > 0.0)) continue;
              cone = std::pow(c, light.falloff);
            }
            const double fall = light.power * cone * dref2 / d2;
            diffuse += fall * ndotl;
            if (ro.specular > 0.0) {
              const double ndoth = dot(nrm, normalized(l + to_camera));
              if (ndoth > spec_floor) specular += fall * ro.specular * std::pow(ndoth, ro.shininess);
            }
          }
          for (int ch = 0; ch < 3; ++ch) lin[ch] = al[ch] * diffuse + specular + ro.ambient * al[ch];
        }
        if (z <= ro.max_depth_mm) depth_mm[pix] = static_cast<float>(z);
      }
      double vig = 1.0;
      if (ro.vignetting_exponent > 0.0) {
        const double q = 1.0 + xn * xn + yn * yn;
        if (integer_vignetting) {
          for (int k = 0; k < static_cast<int>(half_vignetting); ++k) vig /= q;
        } else {
          vig = std::pow(q, -half_vignetting);
        }
      }
      for (int ch = 0; ch < 3; ++ch) linear[pix * 3 + ch] = lin[ch] * vig;
    }
  }
  return linear;
}

RenderedFrame SyntheticColon::render(const CameraPose& pose, const ColonRenderOptions& ro,
                                     uint64_t noise_seed) const {
  ro.validate();
  const Intrinsics K = ro.resolved_intrinsics();
  RenderedFrame out;
  out.height = ro.height;
  out.width = ro.width;
  out.K = K;
  out.pose = pose;
  out.rgb.assign(static_cast<size_t>(ro.height * ro.width * 3), 0);
  out.depth_mm.assign(static_cast<size_t>(ro.height * ro.width), 0.0f);
  // Geometry, shading, exposure, encoding: each stage reads only what the one before made.
  const auto view = impl_->rasterise(pose, ro, K);
  if (!view) return out;  // the camera sees no stretch of the tube
  auto linear = impl_->shade(*view, ro, K, out.depth_mm);
  const double gain = expose(linear, ro);
  encode(linear, gain, ro, noise_seed, out.rgb);
  return out;
}

DepthSample to_depth_sample(const RenderedFrame& frame, std::string id) {
  DepthSample s;
  auto rgb = torch::from_blob(const_cast<uint8_t*>(frame.rgb.data()), {frame.height, frame.width, 3},
                              torch::kUInt8);
  s.rgb = rgb.permute({2, 0, 1}).to(torch::kFloat32).div_(255.0f).contiguous();
  s.gt_depth_mm = torch::from_blob(const_cast<float*>(frame.depth_mm.data()),
                                   {1, frame.height, frame.width}, torch::kFloat32)
                      .clone();
  s.sparse_depth_mm = torch::zeros_like(s.gt_depth_mm);
  s.K = frame.K;
  s.id = std::move(id);
  return s;
}

}  // namespace endoddc::synthetic
