// Sparse measurements honoured at the camera's resolution (README "Sensors and densities").
//
// The network sees the frame at its own (smaller) size, so where a sensor measures densely its
// upsampled depth cannot follow the samples as closely as the samples themselves. This step runs
// after the depth is back on the camera grid: it takes the residuals (sample - network) round the
// samples, interpolates them over the frame by normalised convolution with a heavy-tailed kernel
// (Gaussian-like scales sigma, 4 sigma, 16 sigma; sigma follows the mean spacing of the samples, so
// dense samples correct locally and sparse ones shift whole regions), adds them to the depth and
// returns every measured pixel's own measurement. A sample whose residual disagrees with what its
// neighbours' residuals predict (leave-one-out) by more than the outlier bound is an outlier and
// is ignored. Tensor maths on the depth's device; the sample count and the median disagreement are
// read on the host (they size the kernels and the bound).
#pragma once

#include <cstdint>
#include <string>

#include <torch/torch.h>

#include "endoddc/data/triangulated_fill.h"

namespace endoddc::pipeline {

/// How the residuals at the samples spread between them.
enum class ResidualInterpolation {
  kGaussian,  ///< normalised convolution at every pixel (the scales below)
  kLinear,    ///< barycentric over the samples' Delaunay triangles (data/triangulated_fill.h);
              ///< the normalised convolution outside their convex hull
};
const char* to_string(ResidualInterpolation v);
/// "gaussian" or "linear"; throws io::ConfigError otherwise.
ResidualInterpolation parse_residual_interpolation(const std::string& name);

struct SampleCorrectionOptions {
  bool enabled = true;
  ResidualInterpolation interpolation = ResidualInterpolation::kLinear;
  /// Finest scale sigma = spacing_factor * sqrt(valid pixels / samples) px, at least min_sigma_px.
  /// 0.5 was chosen on a tuning split of its own (README "Sensors and densities"): more pattern x
  /// density cells won than with 1.0, none lost.
  double spacing_factor = 0.5;
  double min_sigma_px = 1.0;
  int64_t scales = 3;          ///< sigma, 4 sigma, 16 sigma, ... (>= 1)
  double coarse_weight = 0.1;  ///< weight of each scale relative to the next finer one, (0, 1]
  /// A residual is an outlier beyond max(outlier_mm, outlier_relative * sample depth,
  /// outlier_spread * the frame's median such disagreement) from the residual its neighbours
  /// predict.
  double outlier_mm = 3.0;
  double outlier_relative = 0.1;
  double outlier_spread = 8.0;
  bool keep_samples = true;    ///< measured pixels (not outliers) return their measurement

  /// Throws io::ConfigError naming the field ("sample_correction.scales ...").
  void validate() const;
};

template <typename V>
void visit(V& v, SampleCorrectionOptions& o) {
  v.field("enabled", o.enabled);
  v.enum_field("interpolation", o.interpolation, parse_residual_interpolation);
  v.field("spacing_factor", o.spacing_factor);
  v.field("min_sigma_px", o.min_sigma_px);
  v.field("scales", o.scales);
  v.field("coarse_weight", o.coarse_weight);
  v.field("outlier_mm", o.outlier_mm);
  v.field("outlier_relative", o.outlier_relative);
  v.field("outlier_spread", o.outlier_spread);
  v.field("keep_samples", o.keep_samples);
}

/// The corrected depth and the samples it kept (the measured valid pixels that are not outliers).
struct CorrectedDepth {
  torch::Tensor depth_mm;  ///< [1,H,W] float32
  torch::Tensor used;      ///< [1,H,W] bool
};

/// depth_mm [1,H,W] float (mm) and valid [1,H,W] bool on one device; sparse_mm [1,H,W] float mm
/// on the same grid (0 = no sample); network_pixel_px: the size of a network pixel in pixels of
/// this grid (1 = the network ran at this resolution). A sample's residual is taken against the
/// network's depth on the sample-free pixels within 1.5 network pixels round it (the network
/// writes each sample into its own pixel, so the residual there is about 0 whatever its error
/// around it); where most of those pixels are samples too, against the depth at the sample. Returns
/// the corrected depth [1,H,W] float32 and the samples used; pixels outside `valid` and frames
/// without a sample at a valid pixel are returned unchanged. `options.enabled` is not consulted
/// (the caller decides).
/// With `interpolation: linear` the residuals spread over `triangulation`, the triangulation of
/// the measured valid pixels (built here when null; the pipeline shares its own with the fine
/// detail); an outlier's corner there takes what its neighbours predict instead of its residual.
CorrectedDepth correct_with_samples(const torch::Tensor& depth_mm, const torch::Tensor& valid,
                                   const torch::Tensor& sparse_mm, const SampleCorrectionOptions& options,
                                   double network_pixel_px = 1.0,
                                   const data::SampleTriangulation* triangulation = nullptr);

/// The residual map the correction adds, [1,H,W] float32, for tests and plots (0 where no sample
/// has weight). `sample_mask` [1,H,W] bool: the samples used.
torch::Tensor interpolate_residuals(const torch::Tensor& residual_mm, const torch::Tensor& sample_mask,
                                    double sigma_px, const SampleCorrectionOptions& options);

}  // namespace endoddc::pipeline
