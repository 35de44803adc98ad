// Line plots as PNG (loss curves of a training run, a metric over a bag's frames), drawn with
// OpenCV so no plotting stack is needed on the robot or in CI.
#pragma once

#include <array>
#include <string>
#include <vector>

namespace endoddc::eval {

struct PlotSeries {
  std::string name;
  std::vector<double> x;
  std::vector<double> y;  ///< same length as x; non-finite points (and y <= 0 on a log axis) are gaps
};

struct LinePlotOptions {
  std::string title;
  std::string x_label;
  std::string y_label;
  bool log_y = false;
  int width = 960;
  int height = 540;
};

/// Draws the series (a colour each, a legend, axes with min/max tick labels) into a PNG. Throws
/// EvalError when no series has a drawable point or the file cannot be written.
void write_line_plot(const std::string& path, const std::vector<PlotSeries>& series, const LinePlotOptions& options);

/// Reads a CSV with a header line into columns by name (numbers; empty or unparsable cells are NaN).
/// Throws EvalError for an unreadable file or a row with another number of cells.
std::vector<std::pair<std::string, std::vector<double>>> read_numeric_csv(const std::string& path);

}  // namespace endoddc::eval
