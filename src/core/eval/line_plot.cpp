#include "endoddc/eval/line_plot.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "endoddc/eval/eval_error.h"

namespace endoddc::eval {
namespace {

// Tableau-like colours (BGR), distinguishable on white.
const std::array<cv::Scalar, 8> kColours{cv::Scalar(180, 119, 31), cv::Scalar(14, 127, 255), cv::Scalar(44, 160, 44),
                                         cv::Scalar(40, 39, 214),   cv::Scalar(189, 103, 148), cv::Scalar(75, 86, 140),
                                         cv::Scalar(194, 119, 227), cv::Scalar(127, 127, 127)};

std::string short_number(double v) {
  std::ostringstream out;
  out.precision(3);
  out << v;
  return out.str();
}

}  // namespace

void write_line_plot(const std::string& path, const std::vector<PlotSeries>& series, const LinePlotOptions& o) {
  auto transform_y = [&](double y) { return o.log_y ? std::log10(y) : y; };
  auto drawable = [&](double x, double y) { return std::isfinite(x) && std::isfinite(y) && (!o.log_y || y > 0); };
  double x_min = std::numeric_limits<double>::infinity(), x_max = -x_min, y_min = x_min, y_max = -x_min;
  for (const auto& s : series) {
    if (s.x.size() != s.y.size()) throw EvalError("plot series '" + s.name + "': x and y differ in length");
    for (size_t i = 0; i < s.x.size(); ++i) {
      if (!drawable(s.x[i], s.y[i])) continue;
      x_min = std::min(x_min, s.x[i]);
      x_max = std::max(x_max, s.x[i]);
      y_min = std::min(y_min, transform_y(s.y[i]));
      y_max = std::max(y_max, transform_y(s.y[i]));
    }
  }
  if (!std::isfinite(x_min)) throw EvalError(path + ": nothing to plot (no finite point in any series)");
  if (x_max == x_min) x_max = x_min + 1;
  if (y_max == y_min) y_max = y_min + 1;

  cv::Mat image(o.height, o.width, CV_8UC3, cv::Scalar(255, 255, 255));
  const int left = 80, right = 180, top = 40, bottom = 50;
  const int plot_w = o.width - left - right, plot_h = o.height - top - bottom;
  auto px = [&](double x) { return left + static_cast<int>(std::lround((x - x_min) / (x_max - x_min) * plot_w)); };
  auto py = [&](double y) {
    return top + plot_h - static_cast<int>(std::lround((transform_y(y) - y_min) / (y_max - y_min) * plot_h));
  };
  const auto black = cv::Scalar(0, 0, 0), grey = cv::Scalar(200, 200, 200);
  cv::rectangle(image, {left, top}, {left + plot_w, top + plot_h}, black, 1);
  const int font = cv::FONT_HERSHEY_SIMPLEX;
  for (int k = 0; k <= 4; ++k) {  // five horizontal grid lines with their values
    const double t = y_min + (y_max - y_min) * k / 4.0;
    const int y = top + plot_h - plot_h * k / 4;
    if (k > 0 && k < 4) cv::line(image, {left + 1, y}, {left + plot_w - 1, y}, grey, 1);
    cv::putText(image, short_number(o.log_y ? std::pow(10.0, t) : t), {5, y + 5}, font, 0.4, black, 1, cv::LINE_AA);
  }
  cv::putText(image, short_number(x_min), {left, top + plot_h + 18}, font, 0.4, black, 1, cv::LINE_AA);
  cv::putText(image, short_number(x_max), {left + plot_w - 40, top + plot_h + 18}, font, 0.4, black, 1, cv::LINE_AA);
  cv::putText(image, o.x_label, {left + plot_w / 2 - 30, o.height - 12}, font, 0.5, black, 1, cv::LINE_AA);
  cv::putText(image, o.y_label + (o.log_y ? " (log)" : ""), {5, top - 12}, font, 0.5, black, 1, cv::LINE_AA);
  cv::putText(image, o.title, {left + 10, 24}, font, 0.6, black, 1, cv::LINE_AA);

  for (size_t k = 0; k < series.size(); ++k) {
    const auto& s = series[k];
    const auto colour = kColours[k % kColours.size()];
    bool pen_down = false;
    cv::Point previous;
    for (size_t i = 0; i < s.x.size(); ++i) {
      if (!drawable(s.x[i], s.y[i])) {
        pen_down = false;  // a gap
        continue;
      }
      const cv::Point p(px(s.x[i]), py(s.y[i]));
      if (pen_down) cv::line(image, previous, p, colour, 2, cv::LINE_AA);
      else cv::circle(image, p, 1, colour, -1, cv::LINE_AA);
      previous = p;
      pen_down = true;
    }
    const int legend_y = top + 20 + 22 * static_cast<int>(k);
    cv::line(image, {left + plot_w + 15, legend_y - 4}, {left + plot_w + 40, legend_y - 4}, colour, 3);
    cv::putText(image, s.name, {left + plot_w + 46, legend_y}, font, 0.45, black, 1, cv::LINE_AA);
  }
  if (!cv::imwrite(path, image)) throw EvalError("cannot write " + path);
}

std::vector<std::pair<std::string, std::vector<double>>> read_numeric_csv(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw EvalError("cannot read " + path);
  auto split = [](const std::string& line) {
    std::vector<std::string> cells;
    std::stringstream stream(line);
    for (std::string cell; std::getline(stream, cell, ',');) cells.push_back(cell);
    if (!line.empty() && line.back() == ',') cells.emplace_back();
    return cells;
  };
  std::string line;
  if (!std::getline(in, line)) throw EvalError(path + ": empty file");
  std::vector<std::pair<std::string, std::vector<double>>> columns;
  for (const auto& name : split(line)) columns.push_back({name, {}});
  for (int64_t row = 2; std::getline(in, line); ++row) {
    if (line.empty()) continue;
    const auto cells = split(line);
    if (cells.size() != columns.size()) {
      throw EvalError(path + ": row " + std::to_string(row) + " has " + std::to_string(cells.size()) + " cells, the header " +
                      std::to_string(columns.size()));
    }
    for (size_t c = 0; c < cells.size(); ++c) {
      char* end = nullptr;
      const double v = std::strtod(cells[c].c_str(), &end);
      const bool parsed = !cells[c].empty() && end != nullptr && *end == '\0';
      columns[c].second.push_back(parsed ? v : std::numeric_limits<double>::quiet_NaN());
    }
  }
  return columns;
}

}  // namespace endoddc::eval
