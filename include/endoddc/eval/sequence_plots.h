// PNG plots of an evaluation over a sequence (a bag, a camera path): the per-frame metrics over
// time for the model and the baselines, and a strip of the model's error maps at evenly spaced
// frames, so a drift, a failure on some frames or a region the network never gets right shows at
// a glance. Written by the evaluator next to summary.json; independent of it.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <torch/torch.h>

namespace endoddc::eval {

/// One curve: y over x (same length).
struct PlotSeries {
  std::string name;
  std::vector<double> x, y;
};

/// A line plot of `series` (one colour each, a legend, axes with the data's range and tick labels)
/// as [height, width, 3] uint8 RGB. Non-finite points are left out. Throws c10::Error for series of
/// unequal x/y length or a canvas smaller than 200x120.
torch::Tensor render_line_plot(const std::vector<PlotSeries>& series, const std::string& title,
                               const std::string& x_label, const std::string& y_label, int64_t width = 900,
                               int64_t height = 340);

/// Error maps [h,w] float mm (NaN = not evaluated) side by side, each under its label (the colour
/// range in a footer), coloured
/// with colorize_error over one [0, max_error_mm] (0 = the 95th percentile of all finite values)
/// and, when wider than max_width, scaled down as one. Returns [H', W', 3] uint8 RGB. Throws
/// c10::Error for no maps, maps of different sizes, or labels of another count.
torch::Tensor render_error_strip(const std::vector<torch::Tensor>& error_maps_mm, const std::vector<std::string>& labels,
                                 double max_error_mm = 0.0, int64_t max_width = 2400);

/// `count` indices spread evenly over [0, n) (all of them when n <= count), first and last included.
std::vector<size_t> evenly_spaced(size_t n, size_t count);

}  // namespace endoddc::eval
