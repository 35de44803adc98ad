// Thresholds shared by the depth losses, the GT downsampling and the metrics (NETWORK.md §11,
// §12.5).
#pragma once

namespace endoddc::train {

/// A depth value (mm) counts as valid ground truth only when it is strictly greater than this.
/// Used for the loss masks, the downsampling validity and the metric mask; the metrics also zero
/// the inverse depth of any value at or below it.
inline constexpr double kValidDepthThresholdMm = 1e-4;

/// Added to denominators (valid-pixel counts in the losses, depths in REL / iRMSE / iMAE / δ) so
/// that they never divide by zero.
inline constexpr double kDepthEpsilon = 1e-8;

}  // namespace endoddc::train
