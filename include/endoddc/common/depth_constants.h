// Depth thresholds every layer shares (NETWORK.md §11, §12.4, §12.5): defined once, here, at the
// ground floor of the core (header-only, no dependencies).
#pragma once

namespace endoddc {

/// A depth value (mm) counts as a valid measurement or valid ground truth only when it is strictly
/// greater than this. Used by the sparse sampling, the loss masks, the downsampling validity and the
/// metric mask; the metrics also zero the inverse depth of any value at or below it.
inline constexpr double kValidDepthThresholdMm = 1e-4;

/// Added to denominators (valid-pixel counts in the losses, depths in REL / iRMSE / iMAE / δ) so
/// that they never divide by zero.
inline constexpr double kDepthEpsilon = 1e-8;

}  // namespace endoddc
