// The sensors a depth-completion model meets, as counts and patterns (DESIGN.md §6).
//
// A robot's sparse depth ranges from a few dozen ToF points to tens of thousands of stereo matches.
// This header turns "N measured pixels with pattern P" into sampler options (for evaluation, where
// the pattern and the count are named), and draws a whole sensor per training sample from a
// documented range (log-uniform count, weighted pattern, optional noise and outliers), so training
// covers what the product is used with. Everything is seeded through the Rng passed in.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "endoddc/data/random.h"
#include "endoddc/data/sparse_sampling.h"

namespace endoddc::data {

using SparsePattern = SparseSamplerOptions::Pattern;

/// "uniform", "grid", "spots", "stereo".
const char* to_string(SparsePattern pattern);
/// Parses the names printed by to_string; throws DataError otherwise.
SparsePattern parse_sparse_pattern(const std::string& name);
const std::vector<std::string>& sparse_pattern_names();

/// `base` (its pattern, the per-pattern shape options and noise) with the count fields set so the
/// pattern measures about `count` pixels of a height x width frame: uniform takes `count` valid
/// pixels; grid picks rows x cols ≈ count with the grid's aspect following the frame; spots picks
/// the lattice spacing that puts `count` spot pixels in its field of view (at least 1 px); stereo
/// keeps `count` of its matchable pixels (fewer where fewer are matchable). Grid and spots lose the
/// points that fall on invalid ground truth. Throws DataError for count <= 0 or an empty frame.
SparseSamplerOptions sensor_for_count(const SparseSamplerOptions& base, int64_t count, int64_t height, int64_t width);

/// The number of distinct pixels that `count` uniform samples of a frame of `reference_pixels`
/// pixels occupy once the frame is resized to `pixels` pixels (samples sharing a pixel merge): about
/// `count` while samples are sparse, approaching `pixels` when they are dense. Training at a size
/// below the camera's uses it so a count means the same density as at the camera.
int64_t count_at_size(int64_t count, int64_t reference_pixels, int64_t pixels);

/// Where every training sample draws its sensor from.
struct SensorRange {
  /// Measured pixels per frame of the reference size, drawn log-uniformly from [min, max].
  int64_t min_points = 30;
  int64_t max_points = 60000;
  int64_t reference_height = 256;  ///< the camera size the counts refer to (count_at_size)
  int64_t reference_width = 320;
  /// Relative frequencies of the patterns (non-negative, not all zero).
  double uniform_weight = 0.4;
  double grid_weight = 0.2;
  double spots_weight = 0.2;
  double stereo_weight = 0.2;
  /// Share of samples whose measurements are noisy; their noise is drawn uniformly up to these.
  double noise_probability = 0.5;
  double max_noise_sigma_mm = 0.2;
  double max_noise_relative = 0.01;
  double max_outlier_fraction = 0.01;

  /// Throws DataError naming the first inconsistent field.
  void validate() const;
};

/// One training sample's sensor for a height x width frame: count, pattern and its shape (grid
/// field of view and jitter, spot radius, stereo texture threshold), noise. Validates `range`.
SparseSamplerOptions draw_sensor(const SensorRange& range, int64_t height, int64_t width, Rng& rng);

// The fields, once, for io/options_document.h (found by argument-dependent lookup).
template <typename V>
void visit(V& v, SensorRange& o) {
  v.field("min_points", o.min_points);
  v.field("max_points", o.max_points);
  v.field("reference_height", o.reference_height);
  v.field("reference_width", o.reference_width);
  v.field("uniform_weight", o.uniform_weight);
  v.field("grid_weight", o.grid_weight);
  v.field("spots_weight", o.spots_weight);
  v.field("stereo_weight", o.stereo_weight);
  v.field("noise_probability", o.noise_probability);
  v.field("max_noise_sigma_mm", o.max_noise_sigma_mm);
  v.field("max_noise_relative", o.max_noise_relative);
  v.field("max_outlier_fraction", o.max_outlier_fraction);
}

/// The pattern shapes and noise of a named sensor (the count comes from sensor_for_count).
template <typename V>
void visit(V& v, SparseSamplerOptions& o) {
  v.enum_field("pattern", o.pattern, parse_sparse_pattern);
  v.field("grid_fov_fraction", o.grid.fov_fraction);
  v.field("grid_jitter_px", o.grid.jitter_px);
  v.field("spot_radius_px", o.spots.radius_px);
  v.field("spot_fov_radius_fraction", o.spots.fov_radius_fraction);
  v.field("spot_jitter_px", o.spots.jitter_px);
  v.field("stereo_window", o.stereo.window);
  v.field("stereo_min_texture", o.stereo.min_texture);
  v.field("stereo_max_intensity", o.stereo.max_intensity);
}

}  // namespace endoddc::data
