// Colour-mapped PNG panels of a depth completion: RGB | sparse | prediction | GT | error, plus a
// depth and an error column for each extra prediction (the classical baselines), each column under
// a label strip. Used by the evaluator and the trainer's validation; independent of both.
//
// Colours: depth with OpenCV's TURBO map over one [min, max] range shared by every depth column of
// the panel (near = red, far = blue), so columns compare pixel by pixel; sparse samples in the same
// colours as dots on black; error |pred - gt| with the VIRIDIS map over [0, max_error] shared by
// every error column. Black is always "no value" (invalid depth, no sample, no GT).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <torch/torch.h>

namespace endoddc::eval {

/// One predicted depth map.
struct PanelColumn {
  std::string label;
  torch::Tensor depth_mm;  ///< [H,W] or [1,H,W] float, mm
  torch::Tensor valid;     ///< [H,W] or [1,H,W] bool; undefined = finite and > kValidDepthThresholdMm
};

struct DepthPanelInput {
  /// [3,H,W] float in [0,1] (RGB), or [H,W,3] uint8 RGB, or [H,W] uint8 grey.
  torch::Tensor rgb;
  torch::Tensor sparse_depth_mm;  ///< [H,W] or [1,H,W] float mm, 0 = no sample
  PanelColumn prediction{"prediction", {}, {}};
  torch::Tensor gt_depth_mm;      ///< [H,W] or [1,H,W] float mm, 0 = invalid
  std::vector<PanelColumn> extras;  ///< each adds a depth and an error column, in order
};

struct DepthPanelOptions {
  /// Depth colour range, mm. When !(min < max) (the default 0, 0) the range of the valid GT is
  /// used, or of the valid prediction where the GT has no valid pixel.
  double min_depth_mm = 0.0;
  double max_depth_mm = 0.0;
  /// Error colour range [0, max], mm; 0 = the nearest-rank 95th percentile of the prediction's
  /// error (at least 0.01 mm), so a few outliers do not wash the map out.
  double max_error_mm = 0.0;
  /// Radius of a sparse sample's dot, px; 0 = max(1, min(H, W) / 100). Where dots overlap, the
  /// nearer sample is drawn (as a visible surface would be).
  int64_t dot_radius_px = 0;
  /// A label strip above each column (name, and the colour range on the GT and error columns).
  bool labels = true;
};

/// Number of columns of a panel with `extras` extra predictions: 5 + 2 * extras.
int64_t panel_column_count(size_t extras);
/// Height of the label strip for columns `width` px wide (0 without labels).
int64_t panel_label_height(int64_t width, bool labels);

/// The panel as [label_height + H, columns * W, 3] uint8 RGB on the CPU. Every tensor must lie on
/// one H x W grid (any device); throws c10::Error (TORCH_CHECK) for a shape or dtype violation.
torch::Tensor render_depth_panel(const DepthPanelInput& input, const DepthPanelOptions& options = {});

/// Depth [H,W] (or [1,H,W]) -> [H,W,3] uint8 RGB over [min_mm, max_mm] (clamped), black where
/// `valid` ([H,W] bool; undefined = finite and > kValidDepthThresholdMm) is false.
torch::Tensor colorize_depth(const torch::Tensor& depth_mm, const torch::Tensor& valid, double min_mm, double max_mm);
/// Sparse depth [H,W] (or [1,H,W], 0 = no sample) -> [H,W,3] uint8 RGB: every sample a filled disc of
/// `radius_px` in colorize_depth's colours on black.
torch::Tensor colorize_sparse(const torch::Tensor& sparse_depth_mm, double min_mm, double max_mm, int64_t radius_px);
/// Absolute error [H,W] (or [1,H,W], mm) -> [H,W,3] uint8 RGB over [0, max_error_mm] (clamped),
/// black where `valid` ([H,W] bool, required) is false.
torch::Tensor colorize_error(const torch::Tensor& error_mm, const torch::Tensor& valid, double max_error_mm);

/// Writes a panel ([h,w,3] uint8 RGB, as render_depth_panel returns) as PNG, creating the parent
/// folders. Throws EvalError naming the file if it cannot be written.
void write_panel_png(const std::string& path, const torch::Tensor& panel_rgb);

}  // namespace endoddc::eval
