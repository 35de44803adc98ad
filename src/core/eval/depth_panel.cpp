#include "endoddc/eval/depth_panel.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "endoddc/common/depth_constants.h"
#include "endoddc/eval/eval_error.h"
#include "endoddc/eval/latency_stats.h"

namespace endoddc::eval {

namespace {

constexpr int kDepthColormap = cv::COLORMAP_TURBO;
constexpr int kErrorColormap = cv::COLORMAP_VIRIDIS;
// Code 0 is reserved for "no value" (drawn black); values use codes 1..255.
constexpr double kCodeSpan = 254.0;
constexpr double kMinAutoErrorMm = 0.01;
constexpr double kAutoErrorPercentile = 95.0;

// [H,W] or [1,H,W] -> [H,W] CPU contiguous in `dtype`.
torch::Tensor as_image(const torch::Tensor& t, torch::ScalarType dtype, const char* what) {
  TORCH_CHECK(t.defined(), "depth panel: ", what, " is undefined");
  TORCH_CHECK(t.dim() == 2 || (t.dim() == 3 && t.size(0) == 1), "depth panel: ", what,
              " must be [H,W] or [1,H,W], got ", t.sizes());
  return (t.dim() == 3 ? t[0] : t).to(torch::kCPU, dtype).contiguous();
}

torch::Tensor as_depth(const torch::Tensor& t, const char* what) {
  TORCH_CHECK(t.defined() && t.is_floating_point(), "depth panel: ", what, " must be a floating-point tensor");
  return as_image(t, torch::kFloat32, what);
}

torch::Tensor valid_of(const torch::Tensor& depth_hw, const torch::Tensor& valid, const char* what) {
  const auto natural = torch::isfinite(depth_hw) & (depth_hw > kValidDepthThresholdMm);
  if (!valid.defined()) return natural;
  TORCH_CHECK(valid.scalar_type() == torch::kBool, "depth panel: the validity of ", what, " must be bool");
  const auto v = as_image(valid, torch::kBool, what);
  TORCH_CHECK(v.sizes() == depth_hw.sizes(), "depth panel: validity ", v.sizes(), " and depth ", depth_hw.sizes(),
              " of ", what, " differ in size");
  // A value that is not finite cannot be drawn, whatever the caller's mask says.
  return v & torch::isfinite(depth_hw);
}

// Owns the tensor a cv::Mat header points into.
struct MatView {
  torch::Tensor storage;
  cv::Mat mat;
};

MatView view_u8(torch::Tensor t, int type) {
  t = t.to(torch::kCPU, torch::kUInt8).contiguous();
  MatView v{t, cv::Mat(static_cast<int>(t.size(0)), static_cast<int>(t.size(1)), type, t.data_ptr<uint8_t>())};
  return v;
}

// Codes of a depth map: nearer = larger, so a max-dilation keeps the nearest sample.
cv::Mat depth_codes(const torch::Tensor& depth_hw, const torch::Tensor& valid_hw, double min_mm, double max_mm) {
  const double span = max_mm - min_mm;
  auto code = (1.0 + torch::round(kCodeSpan * (max_mm - depth_hw.clamp(min_mm, max_mm)) / span));
  code = torch::where(valid_hw, code, torch::zeros_like(code));
  auto view = view_u8(code, CV_8UC1);
  return view.mat.clone();
}

cv::Mat error_codes(const torch::Tensor& error_hw, const torch::Tensor& valid_hw, double max_error_mm) {
  auto code = 1.0 + torch::round(kCodeSpan * (error_hw / max_error_mm).clamp(0.0, 1.0));
  code = torch::where(valid_hw & torch::isfinite(error_hw), code, torch::zeros_like(code));
  auto view = view_u8(code, CV_8UC1);
  return view.mat.clone();
}

// BGR colours of codes, black at code 0.
cv::Mat colour_codes(const cv::Mat& codes, int colormap) {
  cv::Mat bgr;
  cv::applyColorMap(codes, bgr, colormap);
  bgr.setTo(cv::Scalar::all(0), codes == 0);
  return bgr;
}

cv::Mat depth_bgr(const torch::Tensor& depth_hw, const torch::Tensor& valid_hw, double min_mm, double max_mm) {
  return colour_codes(depth_codes(depth_hw, valid_hw, min_mm, max_mm), kDepthColormap);
}

cv::Mat sparse_bgr(const torch::Tensor& sparse_hw, double min_mm, double max_mm, int64_t radius_px) {
  auto codes = depth_codes(sparse_hw, torch::isfinite(sparse_hw) & (sparse_hw > kValidDepthThresholdMm), min_mm, max_mm);
  if (radius_px > 0) {
    const int k = static_cast<int>(2 * radius_px + 1);
    cv::dilate(codes, codes, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(k, k)));
  }
  return colour_codes(codes, kDepthColormap);
}

cv::Mat error_bgr(const torch::Tensor& error_hw, const torch::Tensor& valid_hw, double max_error_mm) {
  return colour_codes(error_codes(error_hw, valid_hw, max_error_mm), kErrorColormap);
}

cv::Mat rgb_to_bgr(const torch::Tensor& rgb, int64_t height, int64_t width) {
  TORCH_CHECK(rgb.defined(), "depth panel: rgb is undefined");
  torch::Tensor hwc;  // [H,W,3] uint8 RGB
  if (rgb.dim() == 3 && rgb.size(0) == 3 && rgb.is_floating_point()) {
    hwc = (rgb.detach().to(torch::kCPU, torch::kFloat32) * 255.0).round().clamp(0, 255).to(torch::kUInt8).permute({1, 2, 0});
  } else if (rgb.dim() == 3 && rgb.size(2) == 3 && rgb.scalar_type() == torch::kUInt8) {
    hwc = rgb.to(torch::kCPU);
  } else if (rgb.dim() == 2 && rgb.scalar_type() == torch::kUInt8) {
    hwc = rgb.to(torch::kCPU).unsqueeze(2).expand({rgb.size(0), rgb.size(1), 3});
  } else {
    TORCH_CHECK(false, "depth panel: rgb must be [3,H,W] float, [H,W,3] uint8 or [H,W] uint8, got ", rgb.sizes(), " ",
                rgb.scalar_type());
  }
  TORCH_CHECK(hwc.size(0) == height && hwc.size(1) == width, "depth panel: rgb is ", hwc.size(0), "x", hwc.size(1),
              ", the depth maps ", height, "x", width);
  auto view = view_u8(hwc, CV_8UC3);
  cv::Mat bgr;
  cv::cvtColor(view.mat, bgr, cv::COLOR_RGB2BGR);
  return bgr;
}

torch::Tensor bgr_to_rgb_tensor(const cv::Mat& bgr) {
  cv::Mat rgb;
  cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  return torch::from_blob(rgb.data, {rgb.rows, rgb.cols, 3}, torch::kUInt8).clone();
}

std::pair<double, double> value_range(const torch::Tensor& depth_hw, const torch::Tensor& valid_hw) {
  const auto values = depth_hw.masked_select(valid_hw);
  if (values.numel() == 0) return {0.0, 0.0};
  return {values.min().item<double>(), values.max().item<double>()};
}

std::string format_mm(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.3g", v);
  return buf;
}

void draw_label(cv::Mat& strip, const std::string& text) {
  if (text.empty() || strip.rows <= 0) return;
  const int font = cv::FONT_HERSHEY_SIMPLEX;
  int baseline = 0;
  const cv::Size unit = cv::getTextSize(text, font, 1.0, 1, &baseline);
  // As large as the strip allows (text ~60 % of its height), shrunk to fit the column.
  double scale = 0.6 * strip.rows / std::max(1, unit.height);
  scale = std::min(scale, (strip.cols - 4.0) / std::max(1, unit.width));
  scale = std::max(scale, 0.2);
  const cv::Size size = cv::getTextSize(text, font, scale, 1, &baseline);
  const cv::Point origin(2, (strip.rows + size.height) / 2);
  cv::putText(strip, text, origin, font, scale, cv::Scalar::all(255), 1, cv::LINE_AA);
}

}  // namespace

int64_t panel_column_count(size_t extras) { return 5 + 2 * static_cast<int64_t>(extras); }

int64_t panel_label_height(int64_t width, bool labels) {
  return labels ? std::clamp<int64_t>(width / 10, 12, 28) : 0;
}

torch::Tensor colorize_depth(const torch::Tensor& depth_mm, const torch::Tensor& valid, double min_mm, double max_mm) {
  TORCH_CHECK(min_mm < max_mm, "colorize_depth: need min_mm < max_mm");
  const auto depth = as_depth(depth_mm, "depth");
  return bgr_to_rgb_tensor(depth_bgr(depth, valid_of(depth, valid, "depth"), min_mm, max_mm));
}

torch::Tensor colorize_sparse(const torch::Tensor& sparse_depth_mm, double min_mm, double max_mm, int64_t radius_px) {
  TORCH_CHECK(min_mm < max_mm, "colorize_sparse: need min_mm < max_mm");
  TORCH_CHECK(radius_px >= 0, "colorize_sparse: radius_px must be >= 0");
  return bgr_to_rgb_tensor(sparse_bgr(as_depth(sparse_depth_mm, "sparse depth"), min_mm, max_mm, radius_px));
}

torch::Tensor colorize_error(const torch::Tensor& error_mm, const torch::Tensor& valid, double max_error_mm) {
  TORCH_CHECK(max_error_mm > 0, "colorize_error: max_error_mm must be positive");
  const auto error = as_depth(error_mm, "error");
  TORCH_CHECK(valid.defined(), "colorize_error: valid is required");
  return bgr_to_rgb_tensor(error_bgr(error, valid_of(error, valid, "error"), max_error_mm));
}

torch::Tensor render_depth_panel(const DepthPanelInput& input, const DepthPanelOptions& options) {
  torch::NoGradGuard no_grad;
  const auto gt = as_depth(input.gt_depth_mm, "ground truth");
  const int64_t h = gt.size(0), w = gt.size(1);
  const auto gt_valid = valid_of(gt, {}, "ground truth");
  const auto sparse = as_depth(input.sparse_depth_mm, "sparse depth");
  TORCH_CHECK(sparse.sizes() == gt.sizes(), "depth panel: sparse depth ", sparse.sizes(), " and ground truth ",
              gt.sizes(), " differ in size");

  struct Column {
    std::string label;
    torch::Tensor depth, valid;  // [H,W]
  };
  std::vector<Column> predictions;
  auto add_prediction = [&](const PanelColumn& c) {
    const auto depth = as_depth(c.depth_mm, c.label.c_str());
    TORCH_CHECK(depth.sizes() == gt.sizes(), "depth panel: ", c.label, " ", depth.sizes(), " and ground truth ",
                gt.sizes(), " differ in size");
    predictions.push_back({c.label, depth, valid_of(depth, c.valid, c.label.c_str())});
  };
  add_prediction(input.prediction);
  for (const auto& extra : input.extras) add_prediction(extra);

  double min_mm = options.min_depth_mm, max_mm = options.max_depth_mm;
  if (!(min_mm < max_mm)) {
    std::tie(min_mm, max_mm) = value_range(gt, gt_valid);
    if (!(min_mm < max_mm) && gt_valid.any().item<bool>()) max_mm = min_mm + 1.0;  // constant GT
    if (!(min_mm < max_mm)) std::tie(min_mm, max_mm) = value_range(predictions[0].depth, predictions[0].valid);
    if (!(min_mm < max_mm)) max_mm = min_mm + 1.0;
  }

  std::vector<torch::Tensor> errors, error_valid;  // per prediction, [H,W]
  for (const auto& p : predictions) {
    errors.push_back((p.depth - gt).abs());
    error_valid.push_back(p.valid & gt_valid);
  }
  double max_error_mm = options.max_error_mm;
  if (!(max_error_mm > 0.0)) {
    const auto e = errors[0].masked_select(error_valid[0]).to(torch::kFloat64).contiguous();
    max_error_mm = 1.0;
    if (e.numel() > 0) {
      std::vector<double> values(e.data_ptr<double>(), e.data_ptr<double>() + e.numel());
      max_error_mm = std::max(kMinAutoErrorMm, nearest_rank_percentile(std::move(values), kAutoErrorPercentile));
    }
  }
  const int64_t radius = options.dot_radius_px > 0 ? options.dot_radius_px : std::max<int64_t>(1, std::min(h, w) / 100);

  std::vector<std::pair<std::string, cv::Mat>> columns;
  const auto sparse_count = (torch::isfinite(sparse) & (sparse > kValidDepthThresholdMm)).sum().item<int64_t>();
  columns.emplace_back("RGB", rgb_to_bgr(input.rgb, h, w));
  columns.emplace_back("sparse (" + std::to_string(sparse_count) + ")", sparse_bgr(sparse, min_mm, max_mm, radius));
  columns.emplace_back(predictions[0].label, depth_bgr(predictions[0].depth, predictions[0].valid, min_mm, max_mm));
  columns.emplace_back("GT " + format_mm(min_mm) + "-" + format_mm(max_mm) + " mm", depth_bgr(gt, gt_valid, min_mm, max_mm));
  columns.emplace_back("error 0-" + format_mm(max_error_mm) + " mm", error_bgr(errors[0], error_valid[0], max_error_mm));
  for (size_t i = 1; i < predictions.size(); ++i) {
    columns.emplace_back(predictions[i].label, depth_bgr(predictions[i].depth, predictions[i].valid, min_mm, max_mm));
    columns.emplace_back(predictions[i].label + " error", error_bgr(errors[i], error_valid[i], max_error_mm));
  }

  const int strip = static_cast<int>(panel_label_height(w, options.labels));
  cv::Mat panel(strip + static_cast<int>(h), static_cast<int>(w) * static_cast<int>(columns.size()), CV_8UC3,
                cv::Scalar::all(0));
  for (size_t i = 0; i < columns.size(); ++i) {
    const int x = static_cast<int>(i) * static_cast<int>(w);
    columns[i].second.copyTo(panel(cv::Rect(x, strip, static_cast<int>(w), static_cast<int>(h))));
    if (strip > 0) {
      cv::Mat label = panel(cv::Rect(x, 0, static_cast<int>(w), strip));
      draw_label(label, columns[i].first);
    }
  }
  return bgr_to_rgb_tensor(panel);
}

void write_panel_png(const std::string& path, const torch::Tensor& panel_rgb) {
  TORCH_CHECK(panel_rgb.defined() && panel_rgb.dim() == 3 && panel_rgb.size(2) == 3 &&
                  panel_rgb.scalar_type() == torch::kUInt8,
              "write_panel_png: expected [h,w,3] uint8, got ",
              panel_rgb.defined() ? panel_rgb.sizes() : c10::IntArrayRef{});
  const auto parent = std::filesystem::path(path).parent_path();
  std::error_code ec;
  if (!parent.empty()) std::filesystem::create_directories(parent, ec);
  if (ec) throw EvalError(path + ": cannot create folder: " + ec.message());
  auto view = view_u8(panel_rgb, CV_8UC3);
  cv::Mat bgr;
  cv::cvtColor(view.mat, bgr, cv::COLOR_RGB2BGR);
  bool written = false;
  try {
    written = cv::imwrite(path, bgr);
  } catch (const cv::Exception& e) {
    throw EvalError(path + ": cannot write PNG: " + e.what());
  }
  if (!written) throw EvalError(path + ": cannot write PNG");
}

}  // namespace endoddc::eval
