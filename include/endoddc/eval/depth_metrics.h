// The 11 depth-completion metrics of the reference evaluation (NETWORK.md §12.5), per image and
// averaged over images.
#pragma once

#include <torch/torch.h>

#include <array>
#include <cstddef>
#include <stdexcept>
#include <string>

namespace endoddc::eval {

/// Thrown when metrics are asked of an image without any valid GT pixel (the reference would
/// return NaN there), or the mean of an empty MetricsAccumulator.
class NoValidDepthError : public std::runtime_error {
 public:
  explicit NoValidDepthError(const std::string& what) : std::runtime_error(what) {}
};

/// Metrics of one image. Depth errors in mm, inverse-depth errors in 1/mm, REL and the δ fractions
/// unitless (δ in [0, 1]).
struct DepthMetrics {
  double rmse = 0.0;
  double mae = 0.0;
  double irmse = 0.0;
  double imae = 0.0;
  double rel = 0.0;
  double delta_1_25 = 0.0;    ///< fraction with max(gt/pred, pred/gt) < 1.25
  double delta_1_25_2 = 0.0;  ///< < 1.25²
  double delta_1_25_3 = 0.0;  ///< < 1.25³
  double delta_1_02 = 0.0;
  double delta_1_05 = 0.0;
  double delta_1_10 = 0.0;

  /// The values in the reference order (the order of names()).
  std::array<double, 11> as_array() const;
  /// "RMSE", "MAE", "iRMSE", "iMAE", "REL", "D1.25", "D1.25^2", "D1.25^3", "D1.02", "D1.05",
  /// "D1.10".
  static const std::array<const char*, 11>& names();
};

/// Metrics of one image, as the reference DCMetric computes them.
///
/// `pred_mm`, `gt_mm`: the same shape, one image: [H,W], [1,H,W] or [1,1,H,W]; floating point, any
/// device; gt 0 = invalid. Pixels with `gt > kValidDepthThresholdMm` are evaluated (N of them).
/// The prediction is NOT clamped. With d = pred − gt and ε = kDepthEpsilon: RMSE = √(Σd²/N),
/// MAE = Σ|d|/N, REL = Σ|d|/(gt+ε)/N; iRMSE / iMAE are the same on 1/(x+ε), where the inverse of a
/// prediction <= kValidDepthThresholdMm is taken as 0; δ_τ is the fraction of
/// max(gt/(pred+ε), pred/(gt+ε)) < τ. As in the reference, a negative prediction makes that ratio
/// negative and therefore counts as within every δ threshold.
/// Elementwise terms are computed in the inputs' dtype (so threshold decisions equal the
/// reference's), sums in double. Not differentiable (inputs are detached).
/// Throws NoValidDepthError when N = 0, c10::Error (TORCH_CHECK) on a shape or dtype violation.
DepthMetrics compute_depth_metrics(const torch::Tensor& pred_mm, const torch::Tensor& gt_mm);

/// Averages per-image metrics (each image weighs the same, as the reference's batch-1 evaluation).
class MetricsAccumulator {
 public:
  void add(const DepthMetrics& metrics);
  /// The mean of every metric over the added images. Throws NoValidDepthError when count() == 0.
  DepthMetrics mean() const;
  size_t count() const { return count_; }

 private:
  std::array<double, 11> sum_{};
  size_t count_ = 0;
};

}  // namespace endoddc::eval
