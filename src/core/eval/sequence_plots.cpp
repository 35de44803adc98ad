#include "endoddc/eval/sequence_plots.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "endoddc/eval/depth_panel.h"

namespace endoddc::eval {
namespace {

// Distinct colours for the curves (RGB): the model first, then the baselines.
const cv::Scalar kPalette[] = {{31, 119, 180}, {255, 127, 14}, {44, 160, 44}, {214, 39, 40}, {148, 103, 189}};
constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;

std::string number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.3g", v);
  return buf;
}

torch::Tensor to_tensor(const cv::Mat& rgb) {
  return torch::from_blob(rgb.data, {rgb.rows, rgb.cols, 3}, torch::kUInt8).clone();
}

}  // namespace

std::vector<size_t> evenly_spaced(size_t n, size_t count) {
  std::vector<size_t> out;
  if (n == 0 || count == 0) return out;
  if (n <= count) {
    for (size_t i = 0; i < n; ++i) out.push_back(i);
    return out;
  }
  if (count == 1) return {0};
  for (size_t k = 0; k < count; ++k) out.push_back(static_cast<size_t>(std::llround(k * (n - 1.0) / (count - 1.0))));
  return out;
}

torch::Tensor render_line_plot(const std::vector<PlotSeries>& series, const std::string& title,
                               const std::string& x_label, const std::string& y_label, int64_t width, int64_t height) {
  TORCH_CHECK(width >= 200 && height >= 120, "render_line_plot: canvas ", width, "x", height, " is too small");
  double x_min = std::numeric_limits<double>::infinity(), x_max = -x_min, y_max = 0.0;
  for (const auto& s : series) {
    TORCH_CHECK(s.x.size() == s.y.size(), "render_line_plot: series '", s.name, "' has ", s.x.size(), " x and ",
                s.y.size(), " y values");
    for (size_t i = 0; i < s.x.size(); ++i) {
      if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) continue;
      x_min = std::min(x_min, s.x[i]);
      x_max = std::max(x_max, s.x[i]);
      y_max = std::max(y_max, s.y[i]);
    }
  }
  if (!(x_min <= x_max)) x_min = 0.0, x_max = 1.0;  // nothing finite: an empty frame
  if (x_max == x_min) x_max = x_min + 1.0;
  if (y_max <= 0.0) y_max = 1.0;
  y_max *= 1.05;  // headroom: the highest point is not on the frame

  cv::Mat canvas(static_cast<int>(height), static_cast<int>(width), CV_8UC3, cv::Scalar::all(255));
  const int left = 64, right = 16, top = 30, bottom = 44;
  const cv::Rect area(left, top, static_cast<int>(width) - left - right, static_cast<int>(height) - top - bottom);
  auto to_px = [&](double x, double y) {
    return cv::Point(area.x + static_cast<int>(std::lround((x - x_min) / (x_max - x_min) * area.width)),
                     area.y + area.height - static_cast<int>(std::lround(y / y_max * area.height)));
  };
  const cv::Scalar grid(225, 225, 225), ink(40, 40, 40);
  for (int k = 0; k <= 4; ++k) {  // y ticks and grid lines
    const double y = y_max * k / 4.0;
    const auto p = to_px(x_min, y);
    cv::line(canvas, p, {area.x + area.width, p.y}, grid, 1);
    cv::putText(canvas, number(y), {4, p.y + 4}, kFont, 0.4, ink, 1, cv::LINE_AA);
  }
  for (int k = 0; k <= 5; ++k) {  // x ticks
    const double x = x_min + (x_max - x_min) * k / 5.0;
    const auto p = to_px(x, 0.0);
    cv::line(canvas, p, {p.x, p.y + 4}, ink, 1);
    cv::putText(canvas, number(x), {p.x - 12, p.y + 18}, kFont, 0.4, ink, 1, cv::LINE_AA);
  }
  cv::rectangle(canvas, area, ink, 1);
  cv::putText(canvas, title, {left, 20}, kFont, 0.5, ink, 1, cv::LINE_AA);
  cv::putText(canvas, x_label, {area.x + area.width / 2 - 30, static_cast<int>(height) - 8}, kFont, 0.45, ink, 1,
              cv::LINE_AA);
  cv::putText(canvas, y_label, {4, 20 + 0}, kFont, 0.4, ink, 1, cv::LINE_AA);

  int legend_x = area.x + area.width - 8;
  for (size_t k = series.size(); k-- > 0;) {  // legend, right-aligned along the top edge
    const auto& s = series[k];
    const auto colour = kPalette[k % (sizeof(kPalette) / sizeof(kPalette[0]))];
    int baseline = 0;
    const auto size = cv::getTextSize(s.name, kFont, 0.45, 1, &baseline);
    legend_x -= size.width + 26;
    cv::line(canvas, {legend_x, 20 - 4}, {legend_x + 18, 20 - 4}, colour, 2);
    cv::putText(canvas, s.name, {legend_x + 22, 20}, kFont, 0.45, ink, 1, cv::LINE_AA);
    std::vector<cv::Point> run;  // a polyline per run of finite points
    auto flush = [&] {
      if (run.size() == 1) cv::circle(canvas, run.front(), 2, colour, cv::FILLED);
      if (run.size() > 1) cv::polylines(canvas, run, false, colour, 2, cv::LINE_AA);
      run.clear();
    };
    for (size_t i = 0; i < s.x.size(); ++i) {
      if (std::isfinite(s.x[i]) && std::isfinite(s.y[i])) {
        run.push_back(to_px(s.x[i], std::min(s.y[i], y_max)));
      } else {
        flush();
      }
    }
    flush();
  }
  return to_tensor(canvas);
}

torch::Tensor render_error_strip(const std::vector<torch::Tensor>& error_maps_mm, const std::vector<std::string>& labels,
                                 double max_error_mm, int64_t max_width) {
  TORCH_CHECK(!error_maps_mm.empty(), "render_error_strip: no error maps");
  TORCH_CHECK(labels.size() == error_maps_mm.size(), "render_error_strip: ", labels.size(), " labels for ",
              error_maps_mm.size(), " maps");
  const auto h = error_maps_mm.front().size(0), w = error_maps_mm.front().size(1);
  std::vector<torch::Tensor> maps;
  for (const auto& m : error_maps_mm) {
    TORCH_CHECK(m.dim() == 2 && m.size(0) == h && m.size(1) == w, "render_error_strip: maps must all be [", h, ",", w,
                "], got ", m.sizes());
    maps.push_back(m.to(torch::kCPU, torch::kFloat));
  }
  if (!(max_error_mm > 0.0)) {
    const auto all = torch::cat(maps).flatten();
    const auto finite = all.masked_select(torch::isfinite(all));
    max_error_mm = finite.numel() > 0 ? std::max(0.01, torch::quantile(finite, 0.95).item<double>()) : 1.0;
  }
  const int64_t label_h = std::max<int64_t>(14, w / 12);
  // Labels above the tiles, the colour range in a footer below them.
  cv::Mat strip(static_cast<int>(h + 2 * label_h), static_cast<int>(w * static_cast<int64_t>(maps.size())), CV_8UC3,
                cv::Scalar::all(0));
  for (size_t k = 0; k < maps.size(); ++k) {
    const auto colour = colorize_error(torch::nan_to_num(maps[k], 0.0), torch::isfinite(maps[k]), max_error_mm);
    const cv::Mat tile(static_cast<int>(h), static_cast<int>(w), CV_8UC3, colour.data_ptr<uint8_t>());
    tile.copyTo(strip(cv::Rect(static_cast<int>(k * w), static_cast<int>(label_h), static_cast<int>(w), static_cast<int>(h))));
    const double scale = std::max(0.3, 0.55 * label_h / 22.0);
    cv::putText(strip, labels[k], {static_cast<int>(k * w) + 3, static_cast<int>(label_h) - 4}, kFont, scale,
                cv::Scalar::all(255), 1, cv::LINE_AA);
  }
  const std::string range = "|model - ground truth|, colour range 0 - " + number(max_error_mm) + " mm (black: not evaluated)";
  cv::putText(strip, range, {3, static_cast<int>(h + 2 * label_h) - 4}, kFont, std::max(0.3, 0.55 * label_h / 22.0),
              cv::Scalar::all(255), 1, cv::LINE_AA);
  if (strip.cols > max_width) {
    const double f = static_cast<double>(max_width) / strip.cols;
    cv::Mat small;
    cv::resize(strip, small, {}, f, f, cv::INTER_AREA);
    return to_tensor(small);
  }
  return to_tensor(strip);
}

}  // namespace endoddc::eval
