// The evaluator's sequence plots: which frames the strip shows, the plot canvas and its curves, the
// strip's layout and its contract.
#include "endoddc/eval/sequence_plots.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace endoddc::eval {
namespace {

TEST(SequencePlots, EvenlySpacedFramesIncludeBothEnds) {
  EXPECT_EQ(evenly_spaced(60, 8), (std::vector<size_t>{0, 8, 17, 25, 34, 42, 51, 59}));
  EXPECT_EQ(evenly_spaced(3, 8), (std::vector<size_t>{0, 1, 2}));
  EXPECT_EQ(evenly_spaced(5, 1), (std::vector<size_t>{0}));
  EXPECT_TRUE(evenly_spaced(0, 8).empty());
}

// Pixels of a plot in a curve's colour (the first palette entry, RGB 31,119,180).
int64_t model_coloured_pixels(const torch::Tensor& plot) {
  const auto r = plot.select(2, 0).to(torch::kInt), g = plot.select(2, 1).to(torch::kInt), b = plot.select(2, 2).to(torch::kInt);
  return ((r - 31).abs().le(10) & (g - 119).abs().le(10) & (b - 180).abs().le(10)).sum().item<int64_t>();
}

TEST(SequencePlots, ALinePlotDrawsEachSeriesOnTheCanvas) {
  PlotSeries model{"model", {0, 1, 2, 3}, {1.0, 1.5, 1.2, 1.1}};
  PlotSeries nearest{"nearest", {0, 1, 2, 3}, {3.0, 3.5, 2.5, 3.1}};
  const auto plot = render_line_plot({model, nearest}, "RMSE", "stamp (s)", "mm", 600, 240);
  EXPECT_EQ(plot.sizes(), (std::vector<int64_t>{240, 600, 3}));
  EXPECT_EQ(plot.scalar_type(), torch::kUInt8);
  EXPECT_GT(model_coloured_pixels(plot), 200);  // the curve and its legend line
  // Without the model's points only its legend line is left.
  model.y.assign(4, std::numeric_limits<double>::quiet_NaN());
  EXPECT_LT(model_coloured_pixels(render_line_plot({model, nearest}, "RMSE", "s", "mm", 600, 240)), 80);
  EXPECT_THROW(render_line_plot({PlotSeries{"bad", {0, 1}, {1}}}, "", "", ""), c10::Error);
  EXPECT_THROW(render_line_plot({}, "", "", "", 100, 50), c10::Error);
}

TEST(SequencePlots, TheErrorStripPutsTheMapsSideBySide) {
  auto a = torch::rand({40, 50}), b = torch::rand({40, 50});
  b.index_put_({0, 0}, std::nan(""));  // not evaluated: black
  const auto strip = render_error_strip({a, b}, {"#0", "#9"});
  ASSERT_EQ(strip.dim(), 3);
  EXPECT_EQ(strip.size(1), 100);
  EXPECT_GT(strip.size(0), 40);  // label row and footer
  const int64_t label_h = (strip.size(0) - 40) / 2;
  EXPECT_TRUE((strip[label_h][50] == 0).all().item<bool>());  // the NaN pixel of the second map
  EXPECT_FALSE((strip[label_h][51] == 0).all().item<bool>());
  // Wider than allowed: scaled down as one.
  EXPECT_EQ(render_error_strip({a, b}, {"#0", "#9"}, 1.0, 50).size(1), 50);
  EXPECT_THROW(render_error_strip({a, torch::rand({30, 50})}, {"#0", "#1"}), c10::Error);
  EXPECT_THROW(render_error_strip({a}, {"#0", "#1"}), c10::Error);
  EXPECT_THROW(render_error_strip({}, {}), c10::Error);
}

}  // namespace
}  // namespace endoddc::eval
