// Depth panels: colour maps (black = no value, near vs far ends, clamping, shared range), sparse
// dots, panel layout and size, PNG writing.
#include "endoddc/eval/depth_panel.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <filesystem>
#include <limits>
#include <string>
#include <utility>

#include "data/temp_dir.h"
#include "endoddc/eval/eval_error.h"
#include "eval/png_size.h"

namespace endoddc::eval {
namespace {

using torch::indexing::None;
using torch::indexing::Slice;

constexpr int64_t kH = 24;
constexpr int64_t kW = 32;

// The colour at (row, col) of an [H,W,3] uint8 image.
torch::Tensor pixel(const torch::Tensor& image, int64_t row, int64_t col) { return image[row][col].to(torch::kInt32); }
bool is_black(const torch::Tensor& image, int64_t row, int64_t col) {
  return image[row][col].sum().item<int64_t>() == 0;
}
bool same(const torch::Tensor& a, const torch::Tensor& b) { return torch::equal(a, b); }

// A ramp of depth 10..90 mm along the columns.
torch::Tensor ramp_depth() {
  return torch::linspace(10.0, 90.0, kW, torch::kFloat32).unsqueeze(0).expand({kH, kW}).contiguous();
}

DepthPanelInput make_input() {
  DepthPanelInput in;
  in.rgb = torch::randint(0, 256, {kH, kW, 3}, torch::kUInt8);
  in.gt_depth_mm = ramp_depth();
  in.sparse_depth_mm = torch::zeros({kH, kW});
  in.sparse_depth_mm[5][5] = 30.0f;
  in.sparse_depth_mm[15][20] = 70.0f;
  in.prediction = {"model", in.gt_depth_mm + 1.0, {}};
  return in;
}

TEST(ColorizeDepth, InvalidIsBlackAndValidIsNot) {
  auto depth = ramp_depth();
  depth[0][0] = 0.0f;
  depth[1][1] = std::numeric_limits<float>::quiet_NaN();
  const auto image = colorize_depth(depth, {}, 10.0, 90.0);
  ASSERT_EQ(image.sizes(), (std::vector<int64_t>{kH, kW, 3}));
  EXPECT_EQ(image.scalar_type(), torch::kUInt8);
  EXPECT_TRUE(is_black(image, 0, 0));
  EXPECT_TRUE(is_black(image, 1, 1));
  EXPECT_FALSE(is_black(image, 2, 2));
  // An explicit mask hides valid depth too.
  auto valid = torch::ones({kH, kW}, torch::kBool);
  valid[3][4] = false;
  const auto masked = colorize_depth(ramp_depth(), valid, 10.0, 90.0);
  EXPECT_TRUE(is_black(masked, 3, 4));
  EXPECT_FALSE(is_black(masked, 3, 5));
}

TEST(ColorizeDepth, NearIsRedFarIsBlueAndOutOfRangeClamps) {
  auto depth = torch::full({1, 4}, 50.0f);
  depth[0][0] = 10.0f;   // the near end
  depth[0][1] = 90.0f;   // the far end
  depth[0][2] = 5.0f;    // nearer than the range
  depth[0][3] = 200.0f;  // farther than the range
  const auto image = colorize_depth(depth, {}, 10.0, 90.0);
  const auto near = pixel(image, 0, 0), far = pixel(image, 0, 1);
  EXPECT_GT(near[0].item<int>(), near[2].item<int>()) << "near should be red: " << near;
  EXPECT_GT(far[2].item<int>(), far[0].item<int>()) << "far should be blue: " << far;
  EXPECT_TRUE(same(pixel(image, 0, 2), near));
  EXPECT_TRUE(same(pixel(image, 0, 3), far));
  // [1,H,W] gives the same image as [H,W].
  EXPECT_TRUE(torch::equal(colorize_depth(depth.unsqueeze(0), {}, 10.0, 90.0), image));
}

TEST(ColorizeSparse, DotsOfTheGivenRadiusOnBlackNearerWins) {
  auto sparse = torch::zeros({kH, kW});
  sparse[10][10] = 50.0f;
  sparse[3][20] = 10.0f;  // near
  sparse[3][22] = 90.0f;  // far, its dot overlaps the near one at column 21
  const auto image = colorize_sparse(sparse, 10.0, 90.0, 2);
  const auto centre = pixel(image, 10, 10);
  EXPECT_FALSE(is_black(image, 10, 10));
  for (auto [r, c] : {std::pair{10, 12}, {10, 8}, {12, 10}, {8, 10}, {11, 11}}) {
    EXPECT_TRUE(same(pixel(image, r, c), centre)) << r << "," << c;
  }
  for (auto [r, c] : {std::pair{10, 13}, {13, 10}, {12, 12}, {0, 0}, {20, 30}}) {
    EXPECT_TRUE(is_black(image, r, c)) << r << "," << c;
  }
  const auto near = colorize_depth(torch::full({1, 1}, 10.0f), {}, 10.0, 90.0)[0][0].to(torch::kInt32);
  EXPECT_TRUE(same(pixel(image, 3, 21), near));
  EXPECT_TRUE(same(pixel(image, 3, 20), near));
  // Radius 0: single pixels.
  const auto single = colorize_sparse(sparse, 10.0, 90.0, 0);
  EXPECT_FALSE(is_black(single, 10, 10));
  EXPECT_TRUE(is_black(single, 10, 11));
}

TEST(ColorizeError, RangeClampAndMask) {
  auto error = torch::tensor({{0.0f, 5.0f, 10.0f, 50.0f, 3.0f}});
  auto valid = torch::ones({1, 5}, torch::kBool);
  valid[0][4] = false;
  const auto image = colorize_error(error, valid, 10.0);
  EXPECT_FALSE(is_black(image, 0, 0));  // zero error is a colour, not "no value"
  EXPECT_FALSE(same(pixel(image, 0, 0), pixel(image, 0, 2)));
  EXPECT_FALSE(same(pixel(image, 0, 1), pixel(image, 0, 2)));
  EXPECT_TRUE(same(pixel(image, 0, 2), pixel(image, 0, 3)));
  EXPECT_TRUE(is_black(image, 0, 4));
  EXPECT_THROW(colorize_error(error, {}, 10.0), c10::Error);
  EXPECT_THROW(colorize_error(error, valid, 0.0), c10::Error);
}

TEST(DepthPanel, LayoutAndSize) {
  EXPECT_EQ(panel_column_count(0), 5);
  EXPECT_EQ(panel_column_count(2), 9);
  auto in = make_input();
  const int64_t strip = panel_label_height(kW, true);
  EXPECT_GT(strip, 0);
  EXPECT_EQ(panel_label_height(kW, false), 0);

  const auto panel = render_depth_panel(in);
  ASSERT_EQ(panel.sizes(), (std::vector<int64_t>{strip + kH, 5 * kW, 3}));
  EXPECT_EQ(panel.scalar_type(), torch::kUInt8);
  // Column 0 is the RGB image itself, under the label strip.
  EXPECT_TRUE(torch::equal(panel.index({Slice(strip, None), Slice(0, kW)}), in.rgb));
  // The labels put some text into the strip.
  EXPECT_GT(panel.index({Slice(0, strip)}).sum().item<int64_t>(), 0);

  in.extras.push_back({"nearest", in.gt_depth_mm, {}});
  in.extras.push_back({"ip_basic", in.gt_depth_mm * 1.1, {}});
  DepthPanelOptions no_labels;
  no_labels.labels = false;
  const auto wide = render_depth_panel(in, no_labels);
  ASSERT_EQ(wide.sizes(), (std::vector<int64_t>{kH, 9 * kW, 3}));
}

TEST(DepthPanel, DepthColumnsShareOneRangeAndErrorsOneScale) {
  auto in = make_input();
  in.prediction = {"model", in.gt_depth_mm, {}};  // perfect
  in.extras.push_back({"off", in.gt_depth_mm + 5.0, {}});
  DepthPanelOptions o;
  o.labels = false;
  o.max_error_mm = 10.0;
  const auto panel = render_depth_panel(in, o);
  auto column = [&](int c) { return panel.index({Slice(), Slice(c * kW, (c + 1) * kW)}); };
  // Prediction (2) equals GT (3) exactly, so their colours are equal.
  EXPECT_TRUE(torch::equal(column(2), column(3)));
  EXPECT_TRUE(torch::equal(column(3), colorize_depth(in.gt_depth_mm, {}, 10.0, 90.0)));
  // The perfect prediction's error column is the colour of zero error everywhere.
  const auto zero = colorize_error(torch::zeros({1, 1}), torch::ones({1, 1}, torch::kBool), 10.0)[0][0];
  EXPECT_TRUE(torch::equal(column(4), zero.expand({kH, kW, 3})));
  // The extra's error column uses the same scale: 5 mm of 10.
  const auto half = colorize_error(torch::full({1, 1}, 5.0f), torch::ones({1, 1}, torch::kBool), 10.0)[0][0];
  EXPECT_TRUE(torch::equal(column(6), half.expand({kH, kW, 3})));
}

TEST(DepthPanel, InvalidPredictionAndGtAreBlackInTheError) {
  auto in = make_input();
  auto valid = torch::ones({kH, kW}, torch::kBool);
  valid.index_put_({Slice(0, 4)}, false);
  in.prediction = {"model", in.gt_depth_mm, valid};
  in.gt_depth_mm = in.gt_depth_mm.clone();
  in.gt_depth_mm[10][10] = 0.0f;
  DepthPanelOptions o;
  o.labels = false;
  const auto panel = render_depth_panel(in, o);
  const auto error = panel.index({Slice(), Slice(4 * kW, 5 * kW)});
  EXPECT_TRUE(is_black(error, 2, 7));    // prediction invalid
  EXPECT_TRUE(is_black(error, 10, 10));  // GT invalid
  EXPECT_FALSE(is_black(error, 12, 12));
  const auto prediction = panel.index({Slice(), Slice(2 * kW, 3 * kW)});
  EXPECT_TRUE(is_black(prediction, 2, 7));
}

TEST(DepthPanel, AcceptsFloatRgbAndChannelFirstDepth) {
  auto in = make_input();
  const auto rgb_u8 = in.rgb.clone();
  in.rgb = rgb_u8.permute({2, 0, 1}).to(torch::kFloat32) / 255.0;
  in.gt_depth_mm = in.gt_depth_mm.unsqueeze(0);
  in.sparse_depth_mm = in.sparse_depth_mm.unsqueeze(0);
  DepthPanelOptions o;
  o.labels = false;
  const auto panel = render_depth_panel(in, o);
  EXPECT_TRUE(torch::equal(panel.index({Slice(), Slice(0, kW)}), rgb_u8));
}

TEST(DepthPanel, RejectsMismatchedSizes) {
  auto in = make_input();
  in.prediction.depth_mm = torch::zeros({kH, kW + 1});
  EXPECT_THROW(render_depth_panel(in), c10::Error);
  in = make_input();
  in.rgb = torch::zeros({kH + 1, kW, 3}, torch::kUInt8);
  EXPECT_THROW(render_depth_panel(in), c10::Error);
  in = make_input();
  in.rgb = torch::zeros({kH, kW, 3}, torch::kFloat32);  // float must be channel-first
  EXPECT_THROW(render_depth_panel(in), c10::Error);
}

TEST(WritePanelPng, WritesAPngOfThePanelsSize) {
  test::TempDir dir("depth_panel");
  const auto panel = render_depth_panel(make_input());
  const auto path = dir.file("nested/folder/panel.png");
  write_panel_png(path, panel);
  const auto size = test::png_size(path);
  ASSERT_TRUE(size.has_value());
  EXPECT_EQ(size->first, static_cast<uint32_t>(panel.size(1)));
  EXPECT_EQ(size->second, static_cast<uint32_t>(panel.size(0)));
}

TEST(WritePanelPng, UnwritablePathThrowsEvalError) {
  test::TempDir dir("depth_panel_bad");
  test::write_text(dir.file("a_file"), "x");
  const auto panel = render_depth_panel(make_input());
  try {
    write_panel_png(dir.file("a_file/panel.png"), panel);
    FAIL() << "no exception";
  } catch (const EvalError& e) {
    EXPECT_NE(std::string(e.what()).find("a_file"), std::string::npos) << e.what();
  }
  EXPECT_THROW(write_panel_png(dir.file("p.png"), torch::zeros({4, 4, 3})), c10::Error);  // not uint8
}

}  // namespace
}  // namespace endoddc::eval
