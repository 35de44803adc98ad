#include "endoddc/data/sensor_range.h"

#include <algorithm>
#include <cmath>

#include "endoddc/data/data_error.h"

namespace endoddc::data {
namespace {

constexpr double kPi = 3.14159265358979323846;

// Pattern shapes a training sample draws from: what ToF modules and stereo matchers vary.
constexpr double kMinGridFov = 0.6;        // a ToF grid spans 60..100 % of the image
constexpr double kMaxGridJitterCells = 0.25;  // of a grid cell
constexpr double kSpotRadiusProbability = 0.3;  // spots wider than one pixel
constexpr double kMaxSpotRadiusPx = 1.5;
constexpr double kMinSpotFov = 0.7;
constexpr double kMinStereoTexture = 0.005, kMaxStereoTexture = 0.04;
constexpr double kMinStereoIntensity = 0.85, kMaxStereoIntensity = 0.98;

SparsePattern draw_pattern(const SensorRange& r, Rng& rng) {
  const double total = r.uniform_weight + r.grid_weight + r.spots_weight + r.stereo_weight;
  double u = rng.uniform() * total;
  if ((u -= r.uniform_weight) < 0.0) return SparsePattern::kUniform;
  if ((u -= r.grid_weight) < 0.0) return SparsePattern::kGrid;
  if ((u -= r.spots_weight) < 0.0) return SparsePattern::kSpots;
  // Rounding can leave u at the very end with a zero stereo weight: take the last non-zero one.
  if (r.stereo_weight > 0.0) return SparsePattern::kStereo;
  if (r.spots_weight > 0.0) return SparsePattern::kSpots;
  if (r.grid_weight > 0.0) return SparsePattern::kGrid;
  return SparsePattern::kUniform;
}

}  // namespace

const char* to_string(SparsePattern pattern) {
  switch (pattern) {
    case SparsePattern::kUniform: return "uniform";
    case SparsePattern::kGrid: return "grid";
    case SparsePattern::kSpots: return "spots";
    case SparsePattern::kStereo: return "stereo";
  }
  return "?";
}

const std::vector<std::string>& sparse_pattern_names() {
  static const std::vector<std::string> names{"uniform", "grid", "spots", "stereo"};
  return names;
}

SparsePattern parse_sparse_pattern(const std::string& name) {
  if (name == "uniform") return SparsePattern::kUniform;
  if (name == "grid") return SparsePattern::kGrid;
  if (name == "spots") return SparsePattern::kSpots;
  if (name == "stereo") return SparsePattern::kStereo;
  throw DataError("sparse pattern", "unknown pattern '" + name + "' (uniform, grid, spots, stereo)");
}

SparseSamplerOptions sensor_for_count(const SparseSamplerOptions& base, int64_t count, int64_t height, int64_t width) {
  if (count <= 0) throw DataError("sensor_for_count", "count must be > 0, got " + std::to_string(count));
  if (height <= 0 || width <= 0) throw DataError("sensor_for_count", "empty frame");
  SparseSamplerOptions o = base;
  switch (o.pattern) {
    case SparsePattern::kUniform:
      o.uniform_count = count;
      break;
    case SparsePattern::kGrid: {
      // rows / cols = h / w keeps the cells square; each axis has at most one point per pixel.
      const double span_h = std::max(1.0, o.grid.fov_fraction * height);
      const double span_w = std::max(1.0, o.grid.fov_fraction * width);
      const double rows = std::sqrt(static_cast<double>(count) * span_h / span_w);
      o.grid.rows = std::clamp<int64_t>(std::llround(rows), 1, static_cast<int64_t>(span_h));
      o.grid.cols = std::clamp<int64_t>(std::llround(static_cast<double>(count) / o.grid.rows), 1,
                                        static_cast<int64_t>(span_w));
      break;
    }
    case SparsePattern::kSpots: {
      // Area of the field-of-view circle inside the frame (whole frame from the half diagonal on).
      const double radius = o.spots.fov_radius_fraction * 0.5 * std::hypot(static_cast<double>(height),
                                                                            static_cast<double>(width));
      const double frame_area = static_cast<double>(height) * static_cast<double>(width);
      const double area = std::min(frame_area, kPi * radius * radius);
      const double pixels_per_spot = std::max(1.0, kPi * o.spots.radius_px * o.spots.radius_px);
      const double spots = std::max(1.0, static_cast<double>(count) / pixels_per_spot);
      // A hexagonal lattice of spacing s has one site per s^2 * sqrt(3) / 2 of area.
      o.spots.spacing_px = std::max(1.0, std::sqrt(area / (spots * std::sqrt(3.0) / 2.0)));
      break;
    }
    case SparsePattern::kStereo:
      o.stereo.target_count = count;
      break;
  }
  return o;
}

int64_t count_at_size(int64_t count, int64_t reference_pixels, int64_t pixels) {
  if (count <= 0 || reference_pixels <= 0 || pixels <= 0) return std::max<int64_t>(count, 0);
  if (pixels >= reference_pixels) return count;
  // Each of the `pixels` pixels gathers reference_pixels / pixels reference pixels; it is hit
  // unless all of them are missed.
  const double share = std::min(1.0, static_cast<double>(count) / static_cast<double>(reference_pixels));
  const double hit = 1.0 - std::pow(1.0 - share, static_cast<double>(reference_pixels) / static_cast<double>(pixels));
  return std::max<int64_t>(1, std::llround(hit * static_cast<double>(pixels)));
}

void SensorRange::validate() const {
  auto fail = [](const std::string& what) { throw DataError("SensorRange", what); };
  if (min_points <= 0 || max_points < min_points) fail("need 0 < min_points <= max_points");
  if (reference_height <= 0 || reference_width <= 0) fail("need a positive reference size");
  const double weights[] = {uniform_weight, grid_weight, spots_weight, stereo_weight};
  for (const double w : weights) {
    if (!(w >= 0.0) || !std::isfinite(w)) fail("pattern weights must be finite and >= 0");
  }
  if (uniform_weight + grid_weight + spots_weight + stereo_weight <= 0.0) fail("at least one pattern weight must be > 0");
  if (!(noise_probability >= 0.0 && noise_probability <= 1.0)) fail("noise_probability must be in [0, 1]");
  if (!(max_noise_sigma_mm >= 0.0) || !(max_noise_relative >= 0.0)) fail("noise bounds must be >= 0");
  if (!(max_outlier_fraction >= 0.0 && max_outlier_fraction <= 1.0)) fail("max_outlier_fraction must be in [0, 1]");
}

SparseSamplerOptions draw_sensor(const SensorRange& range, int64_t height, int64_t width, Rng& rng) {
  range.validate();
  const double log_count = rng.uniform(std::log(static_cast<double>(range.min_points)),
                                       std::log(static_cast<double>(range.max_points) + 1.0));
  const auto reference_count = std::clamp<int64_t>(std::llround(std::exp(log_count)), range.min_points, range.max_points);
  const int64_t count = count_at_size(reference_count, range.reference_height * range.reference_width, height * width);

  SparseSamplerOptions base;
  base.pattern = draw_pattern(range, rng);
  switch (base.pattern) {
    case SparsePattern::kUniform:
      break;
    case SparsePattern::kGrid:
      base.grid.fov_fraction = rng.uniform(kMinGridFov, 1.0);
      break;
    case SparsePattern::kSpots:
      base.spots.fov_radius_fraction = rng.uniform(kMinSpotFov, 1.0);
      base.spots.radius_px = rng.bernoulli(kSpotRadiusProbability) ? rng.uniform(0.5, kMaxSpotRadiusPx) : 0.0;
      break;
    case SparsePattern::kStereo:
      base.stereo.min_texture = rng.uniform(kMinStereoTexture, kMaxStereoTexture);
      base.stereo.max_intensity = rng.uniform(kMinStereoIntensity, kMaxStereoIntensity);
      break;
  }
  auto sensor = sensor_for_count(base, count, height, width);
  if (sensor.pattern == SparsePattern::kGrid) {
    const double cell = std::min(sensor.grid.fov_fraction * height / sensor.grid.rows,
                                 sensor.grid.fov_fraction * width / sensor.grid.cols);
    sensor.grid.jitter_px = rng.uniform(0.0, kMaxGridJitterCells * cell);
  }
  if (rng.bernoulli(range.noise_probability)) {
    DepthNoiseOptions noise;
    noise.sigma_mm = rng.uniform(0.0, range.max_noise_sigma_mm);
    noise.relative = rng.uniform(0.0, range.max_noise_relative);
    noise.outlier_fraction = rng.uniform(0.0, range.max_outlier_fraction);
    sensor.noise = noise;
  }
  return sensor;
}

}  // namespace endoddc::data
