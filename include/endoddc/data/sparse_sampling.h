// Sparse-depth simulation: which pixels of the ground truth a depth sensor would measure.
//
// Every pattern takes the ground truth gt_depth_mm [1,H,W] float32 (mm, 0 = invalid; any device,
// computed on the CPU) and returns sparse depth [1,H,W] float32 on the same device: the GT value
// at measured pixels, 0 elsewhere. Only valid GT pixels (value > kValidDepthThresholdMm, common/depth_constants.h) are ever
// measured, so without noise every non-zero output equals the GT exactly. All randomness comes
// from the Rng passed in. Tensor contract violations throw c10::Error; bad options throw
// DataError("<options struct>", ...).
#pragma once

#include <cstdint>
#include <optional>

#include <torch/torch.h>

#include "endoddc/common/depth_constants.h"
#include "endoddc/data/depth_sample.h"
#include "endoddc/data/random.h"

namespace endoddc::data {

/// The reference protocol (NETWORK.md §12.4): a uniformly random permutation of the valid pixels,
/// of which the first `count` are kept (all of them if fewer are valid).
torch::Tensor sample_uniform(const torch::Tensor& gt_depth_mm, int64_t count, Rng& rng);

/// ToF-like regular grid: rows x cols measurement points evenly spread over the central
/// fov_fraction of the image (point centres at the centres of the grid cells), each moved by a
/// seeded offset of up to jitter_px; a point whose pixel has invalid GT gives no measurement.
struct GridPatternOptions {
  int64_t rows = 8;
  int64_t cols = 8;
  double fov_fraction = 0.8;  ///< share of height and width the grid spans, (0, 1]
  double jitter_px = 0.0;
};
torch::Tensor sample_grid(const torch::Tensor& gt_depth_mm, const GridPatternOptions& options, Rng& rng);

/// Structured-light / spot ToF: a hexagonal lattice of spots spacing_px apart (random sub-pixel
/// phase, optional jitter), inside a circle of fov_radius_fraction of the half-diagonal round the
/// image centre; every valid pixel within radius_px of a spot centre is measured
/// (radius_px = 0: the spot's centre pixel only).
struct SpotPatternOptions {
  double spacing_px = 12.0;
  double radius_px = 0.0;
  double fov_radius_fraction = 1.0;
  double jitter_px = 0.0;
};
torch::Tensor sample_spots(const torch::Tensor& gt_depth_mm, const SpotPatternOptions& options, Rng& rng);

/// Stereo-like: a stereo matcher finds depth where the image has texture and is not saturated by a
/// specular highlight, away from depth discontinuities (occlusions); of those pixels a seeded
/// random share `density` is kept. Texture = standard deviation of the grey image (0..1) over a
/// window x window neighbourhood.
struct StereoPatternOptions {
  int64_t window = 7;                    ///< odd window size of the texture measure
  double min_texture = 0.02;             ///< pixels with less local std. dev. are missing
  double max_intensity = 0.95;           ///< pixels with a brighter channel (specular) are missing
  double max_relative_depth_step = 0.05; ///< missing where |d(depth)| / depth to a 4-neighbour exceeds this
  double density = 0.3;                  ///< share of the surviving pixels kept, (0, 1]
  /// > 0: keep this many of the surviving pixels (a uniform choice; all when fewer survive)
  /// instead of the share `density`.
  int64_t target_count = 0;
};
/// rgb: [3,H,W] float in [0,1] on the GT's grid.
torch::Tensor sample_stereo(const torch::Tensor& gt_depth_mm, const torch::Tensor& rgb,
                            const StereoPatternOptions& options, Rng& rng);

/// Gaussian depth noise with a standard deviation sigma_mm + relative * depth, and a share of
/// outliers drawn uniformly in (0, 2 * depth]; only measured pixels change, results stay > 0.
struct DepthNoiseOptions {
  double sigma_mm = 0.0;
  double relative = 0.01;
  double outlier_fraction = 0.0;
};
torch::Tensor add_depth_noise(const torch::Tensor& sparse_depth_mm, const DepthNoiseOptions& options, Rng& rng);

/// Training mask-out (NETWORK.md §11.6): with probability `rate` draw keep_p ~ U(0,1) and keep
/// each measurement with probability keep_p; otherwise return the input unchanged.
torch::Tensor random_mask_out(const torch::Tensor& sparse_depth_mm, double rate, Rng& rng);

/// A complete sensor model for the datasets.
struct SparseSamplerOptions {
  enum class Pattern { kUniform, kGrid, kSpots, kStereo };
  Pattern pattern = Pattern::kUniform;
  int64_t uniform_count = 500;
  GridPatternOptions grid;
  SpotPatternOptions spots;
  StereoPatternOptions stereo;
  std::optional<DepthNoiseOptions> noise;  ///< unset = exact GT values
  double mask_out_rate = 0.0;              ///< random_mask_out rate (training only)
};
/// The sparse depth of a sample under `options`: pattern, then noise, then mask-out.
torch::Tensor simulate_sparse_depth(const DepthSample& sample, const SparseSamplerOptions& options, Rng& rng);

}  // namespace endoddc::data
