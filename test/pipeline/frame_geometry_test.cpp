// FrameGeometry: intrinsics, images, sparse samples and dense depth kept on one consistent mapping
// between the camera grid and the network grid.
#include "endoddc/pipeline/frame_geometry.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <torch/torch.h>

#include "endoddc/data/intrinsics.h"
#include "endoddc/pipeline/input_error.h"

namespace endoddc::pipeline {
namespace {

struct GeometryCase {
  int64_t input_height, input_width, network_height, network_width;
  FitMode mode;
};

std::string case_name(const testing::TestParamInfo<GeometryCase>& info) {
  const auto& c = info.param;
  return std::to_string(c.input_height) + "x" + std::to_string(c.input_width) + "_to_" +
         std::to_string(c.network_height) + "x" + std::to_string(c.network_width) +
         (c.mode == FitMode::kCrop ? "_crop" : "_pad");
}

FrameGeometry make_geometry(const GeometryCase& c) {
  return FrameGeometry(c.input_height, c.input_width, c.network_height, c.network_width, c.mode);
}

// Supported network columns (or rows) [first, last], read off network_support().
std::pair<int64_t, int64_t> supported_range(const torch::Tensor& support_1d) {
  const auto indices = support_1d.nonzero().view(-1);
  return {indices.min().item<int64_t>(), indices.max().item<int64_t>()};
}

class FrameGeometryCases : public testing::TestWithParam<GeometryCase> {};

TEST_P(FrameGeometryCases, SizesFollowTheFitMode) {
  const auto& c = GetParam();
  const auto geometry = make_geometry(c);
  const double scale_h = double(c.network_height) / double(c.input_height);
  const double scale_w = double(c.network_width) / double(c.input_width);
  const double scale =
      c.mode == FitMode::kCrop ? std::max(scale_h, scale_w) : std::min(scale_h, scale_w);
  EXPECT_EQ(geometry.resized_height(), std::llround(double(c.input_height) * scale));
  EXPECT_EQ(geometry.resized_width(), std::llround(double(c.input_width) * scale));
  EXPECT_DOUBLE_EQ(geometry.scale_x(), double(geometry.resized_width()) / double(c.input_width));
  EXPECT_DOUBLE_EQ(geometry.scale_y(), double(geometry.resized_height()) / double(c.input_height));
  if (c.mode == FitMode::kCrop) {
    // The resized frame covers the window: nothing to pad.
    EXPECT_GE(geometry.offset_top(), 0);
    EXPECT_GE(geometry.offset_left(), 0);
    EXPECT_GE(geometry.resized_height() - geometry.offset_top(), c.network_height);
    EXPECT_GE(geometry.resized_width() - geometry.offset_left(), c.network_width);
  } else {
    EXPECT_LE(geometry.offset_top(), 0);
    EXPECT_LE(geometry.offset_left(), 0);
    EXPECT_LE(geometry.resized_height() - geometry.offset_top(), c.network_height);
    EXPECT_LE(geometry.resized_width() - geometry.offset_left(), c.network_width);
  }
  // Centred: the two margins differ by at most one pixel.
  const int64_t bottom = geometry.resized_height() - c.network_height - geometry.offset_top();
  const int64_t right = geometry.resized_width() - c.network_width - geometry.offset_left();
  EXPECT_LE(std::abs(bottom - geometry.offset_top()), 1);
  EXPECT_LE(std::abs(right - geometry.offset_left()), 1);
  EXPECT_FALSE(geometry.identity());
}

TEST_P(FrameGeometryCases, IntrinsicsFollowThePixelMapping) {
  const auto& c = GetParam();
  const auto geometry = make_geometry(c);
  const auto K = data::c3vd_camera().at_size(c.input_width, c.input_height);
  const auto K_network = geometry.to_network(K);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> lateral(-60.0, 60.0);
  std::uniform_real_distribution<double> forward(5.0, 150.0);
  for (int i = 0; i < 200; ++i) {
    const double x = lateral(rng), y = lateral(rng), z = forward(rng);
    const double u = K.fx * x / z + K.cx, v = K.fy * y / z + K.cy;
    const auto [u_n, v_n] = geometry.to_network(u, v);
    EXPECT_NEAR(u_n, K_network.fx * x / z + K_network.cx, 1e-9);
    EXPECT_NEAR(v_n, K_network.fy * y / z + K_network.cy, 1e-9);
    const auto [u_back, v_back] = geometry.to_input(u_n, v_n);
    EXPECT_NEAR(u_back, u, 1e-9);
    EXPECT_NEAR(v_back, v, 1e-9);
  }
}

TEST_P(FrameGeometryCases, RgbFollowsTheMapping) {
  const auto& c = GetParam();
  const auto geometry = make_geometry(c);
  // Ramps of the input column and row: away from the border each network pixel reads the value at
  // its to_input() coordinate. Bilinear is exact on them; the antialiasing filter sampled at a
  // non-integer scale is not quite (up to ~0.05 input pixels), while a wrong offset or scale would
  // be off by a whole network pixel (>= 0.75 input pixels in these cases).
  constexpr double kTolerance = 0.1;
  const auto u =
      torch::arange(c.input_width, torch::kFloat).view({1, -1}).expand({c.input_height, -1});
  const auto v =
      torch::arange(c.input_height, torch::kFloat).view({-1, 1}).expand({-1, c.input_width});
  const auto rgb = torch::stack({u, v, torch::ones_like(u)});  // [3,H,W]
  const auto network_rgb = geometry.rgb_to_network(rgb);
  ASSERT_EQ(network_rgb.sizes(), (std::vector<int64_t>{3, c.network_height, c.network_width}));
  const auto support = geometry.network_support()[0];  // [h,w]
  const auto acc = network_rgb.accessor<float, 3>();
  const auto support_acc = support.accessor<bool, 2>();
  // The antialiasing filter reaches 1/scale input pixels: stay clear of the border by twice that.
  const double margin = 2.0 / std::min(geometry.scale_x(), geometry.scale_y()) + 1.0;
  int64_t checked = 0;
  for (int64_t r = 0; r < c.network_height; ++r) {
    for (int64_t col = 0; col < c.network_width; ++col) {
      if (!support_acc[r][col]) {
        ASSERT_EQ(acc[2][r][col], 0.0f) << "padding at " << r << "," << col;
        continue;
      }
      EXPECT_NEAR(acc[2][r][col], 1.0f, 1e-5);
      const auto [u_in, v_in] = geometry.to_input(double(col), double(r));
      if (u_in < margin || u_in > double(c.input_width) - 1 - margin || v_in < margin ||
          v_in > double(c.input_height) - 1 - margin) {
        continue;
      }
      ASSERT_NEAR(acc[0][r][col], u_in, kTolerance) << "at " << r << "," << col;
      ASSERT_NEAR(acc[1][r][col], v_in, kTolerance) << "at " << r << "," << col;
      ++checked;
    }
  }
  EXPECT_GT(checked, support.sum().item<int64_t>() / 4);
}

TEST_P(FrameGeometryCases, SupportIsFalseExactlyOnThePadding) {
  const auto& c = GetParam();
  const auto geometry = make_geometry(c);
  const auto support = geometry.network_support();
  ASSERT_EQ(support.sizes(), (std::vector<int64_t>{1, c.network_height, c.network_width}));
  ASSERT_EQ(support.scalar_type(), torch::kBool);
  const auto acc = support.accessor<bool, 3>();
  for (int64_t r = 0; r < c.network_height; ++r) {
    for (int64_t col = 0; col < c.network_width; ++col) {
      const int64_t resized_r = r + geometry.offset_top(), resized_c = col + geometry.offset_left();
      const bool on_image = resized_r >= 0 && resized_r < geometry.resized_height() &&
                            resized_c >= 0 && resized_c < geometry.resized_width();
      ASSERT_EQ(acc[0][r][col], on_image) << "at " << r << "," << col;
    }
  }
  if (c.mode == FitMode::kCrop) {
    EXPECT_TRUE(support.all().item<bool>());
  }
}

TEST_P(FrameGeometryCases, SparseSamplesMoveAtMostHalfANetworkPixel) {
  const auto& c = GetParam();
  const auto geometry = make_geometry(c);
  torch::manual_seed(3);
  // Unique integer depths (exact in float32) identify each sample after the mapping.
  const auto chosen = torch::rand({1, c.input_height, c.input_width}) < 0.2;
  const int64_t count = chosen.sum().item<int64_t>();
  auto sparse_mm = torch::zeros({1, c.input_height, c.input_width});
  sparse_mm.masked_scatter_(chosen, torch::randperm(count).to(torch::kFloat) + 1.0f);
  const auto network_mm = geometry.sparse_to_network(sparse_mm);
  ASSERT_EQ(network_mm.sizes(), (std::vector<int64_t>{1, c.network_height, c.network_width}));

  // Where each sample went, by its depth.
  std::map<float, std::pair<int64_t, int64_t>> landed;
  const auto out = network_mm.accessor<float, 3>();
  for (int64_t r = 0; r < c.network_height; ++r) {
    for (int64_t col = 0; col < c.network_width; ++col) {
      if (out[0][r][col] != 0.0f) landed[out[0][r][col]] = {r, col};
    }
  }
  // Expected: each sample on the pixel nearest to its mapped centre, the smallest depth per pixel.
  std::map<std::pair<int64_t, int64_t>, float> expected;
  const auto in = sparse_mm.accessor<float, 3>();
  int64_t landed_samples = 0;
  for (int64_t v = 0; v < c.input_height; ++v) {
    for (int64_t u = 0; u < c.input_width; ++u) {
      const float depth = in[0][v][u];
      if (depth == 0.0f) continue;
      const auto [u_n, v_n] = geometry.to_network(double(u), double(v));
      const auto it = landed.find(depth);
      if (it != landed.end()) {
        ++landed_samples;
        ASSERT_LE(std::abs(double(it->second.second) - u_n), 0.5 + 1e-9) << "sample " << depth;
        ASSERT_LE(std::abs(double(it->second.first) - v_n), 0.5 + 1e-9) << "sample " << depth;
      }
      const auto pixel = std::make_pair(static_cast<int64_t>(std::floor(v_n + 0.5)),
                                        static_cast<int64_t>(std::floor(u_n + 0.5)));
      if (pixel.first < 0 || pixel.first >= c.network_height || pixel.second < 0 ||
          pixel.second >= c.network_width) {
        ASSERT_TRUE(it == landed.end()) << "sample " << depth << " outside the window was kept";
        continue;
      }
      auto [slot, inserted] = expected.emplace(pixel, depth);
      if (!inserted) slot->second = std::min(slot->second, depth);
    }
  }
  EXPECT_EQ(landed_samples, static_cast<int64_t>(landed.size()));
  ASSERT_EQ(expected.size(), landed.size());
  for (const auto& [pixel, depth] : expected) {
    ASSERT_EQ(out[0][pixel.first][pixel.second], depth)
        << "at " << pixel.first << "," << pixel.second;
  }
  EXPECT_TRUE(torch::equal(geometry.sparse_to_network(sparse_mm), network_mm));  // deterministic
}

TEST_P(FrameGeometryCases, ConstantDepthMapsBackToTheConstant) {
  const auto& c = GetParam();
  const auto geometry = make_geometry(c);
  const auto restored =
      geometry.depth_to_input(torch::full({1, c.network_height, c.network_width}, 42.0f));
  ASSERT_EQ(restored.depth_mm.sizes(), (std::vector<int64_t>{1, c.input_height, c.input_width}));
  ASSERT_EQ(restored.valid.sizes(), restored.depth_mm.sizes());
  ASSERT_EQ(restored.valid.scalar_type(), torch::kBool);
  const auto valid_mm = restored.depth_mm.masked_select(restored.valid);
  ASSERT_GT(valid_mm.numel(), 0);
  EXPECT_LT((valid_mm - 42.0f).abs().max().item<float>(), 1e-4f);
  EXPECT_EQ(restored.depth_mm.masked_select(restored.valid.logical_not()).abs().sum().item<float>(),
            0.0f);
}

TEST_P(FrameGeometryCases, ValidMeansMappedIntoTheWindow) {
  const auto& c = GetParam();
  const auto geometry = make_geometry(c);
  const auto restored =
      geometry.depth_to_input(torch::ones({1, c.network_height, c.network_width}));
  if (c.mode == FitMode::kPad) {
    EXPECT_TRUE(restored.valid.all().item<bool>());
    return;
  }
  const auto valid = restored.valid.accessor<bool, 3>();
  for (int64_t v = 0; v < c.input_height; ++v) {
    for (int64_t u = 0; u < c.input_width; ++u) {
      const auto [u_n, v_n] = geometry.to_network(double(u), double(v));
      const bool in_window = u_n >= -0.5 && u_n <= double(c.network_width) - 0.5 && v_n >= -0.5 &&
                             v_n <= double(c.network_height) - 0.5;
      ASSERT_EQ(valid[0][v][u], in_window) << "at " << v << "," << u;
    }
  }
}

TEST_P(FrameGeometryCases, LinearRampMapsBackExactly) {
  const auto& c = GetParam();
  const auto geometry = make_geometry(c);
  const auto support = geometry.network_support()[0];
  const auto [first_col, last_col] = supported_range(support.any(0));
  const auto [first_row, last_row] = supported_range(support.any(1));
  // depth = 100 + 2 u_n + 3 v_n (mm) on the network grid.
  const auto cols = torch::arange(c.network_width, torch::kFloat).view({1, 1, -1});
  const auto rows = torch::arange(c.network_height, torch::kFloat).view({1, -1, 1});
  const auto ramp_mm = 100.0f + 2.0f * cols + 3.0f * rows;  // [1,h,w]
  const auto restored = geometry.depth_to_input(ramp_mm);
  const auto depth = restored.depth_mm.accessor<float, 3>();
  const auto valid = restored.valid.accessor<bool, 3>();
  int64_t unclamped = 0, total = 0;
  for (int64_t v = 0; v < c.input_height; ++v) {
    for (int64_t u = 0; u < c.input_width; ++u) {
      if (!valid[0][v][u]) continue;
      ++total;
      const auto [u_n, v_n] = geometry.to_network(double(u), double(v));
      const double u_s = std::clamp(u_n, double(first_col), double(last_col));
      const double v_s = std::clamp(v_n, double(first_row), double(last_row));
      if (u_s == u_n && v_s == v_n) ++unclamped;
      ASSERT_NEAR(depth[0][v][u], 100.0 + 2.0 * u_s + 3.0 * v_s, 2e-3) << "at " << v << "," << u;
    }
  }
  EXPECT_GT(unclamped, total / 2);
}

TEST_P(FrameGeometryCases, PaddingNeverLeaksIntoTheRestoredDepth) {
  const auto& c = GetParam();
  const auto geometry = make_geometry(c);
  const auto support = geometry.network_support();
  for (const float poison : {1e30f, std::numeric_limits<float>::quiet_NaN()}) {
    const auto network_mm = torch::where(support, torch::full(support.sizes(), 10.0f),
                                         torch::full(support.sizes(), poison));
    const auto restored = geometry.depth_to_input(network_mm);
    ASSERT_TRUE(torch::isfinite(restored.depth_mm).all().item<bool>());
    EXPECT_LT(restored.depth_mm.max().item<float>(), 10.001f);
    EXPECT_LT((restored.depth_mm.masked_select(restored.valid) - 10.0f).abs().max().item<float>(),
              1e-4f);
  }
}

INSTANTIATE_TEST_SUITE_P(Sizes, FrameGeometryCases,
                         testing::Values(GeometryCase{1080, 1350, 256, 320, FitMode::kCrop},
                                         GeometryCase{1080, 1350, 256, 320, FitMode::kPad},
                                         GeometryCase{1024, 1280, 256, 352, FitMode::kCrop},
                                         GeometryCase{1024, 1280, 256, 352, FitMode::kPad},
                                         GeometryCase{480, 640, 256, 320, FitMode::kCrop},
                                         GeometryCase{480, 640, 256, 320, FitMode::kPad},
                                         GeometryCase{200, 300, 256, 320, FitMode::kCrop},
                                         GeometryCase{200, 300, 256, 320, FitMode::kPad},
                                         GeometryCase{479, 641, 255, 321, FitMode::kCrop},
                                         GeometryCase{479, 641, 255, 321, FitMode::kPad},
                                         GeometryCase{37, 53, 16, 24, FitMode::kCrop},
                                         GeometryCase{37, 53, 16, 24, FitMode::kPad},
                                         GeometryCase{256, 330, 256, 320, FitMode::kCrop},
                                         GeometryCase{600, 200, 256, 320, FitMode::kPad}),
                         case_name);

TEST(FrameGeometry, KnownSizes) {
  const FrameGeometry crop(480, 640, 256, 320, FitMode::kCrop);
  EXPECT_EQ(crop.resized_height(), 256);
  EXPECT_EQ(crop.resized_width(), 341);
  EXPECT_EQ(crop.offset_top(), 0);
  EXPECT_EQ(crop.offset_left(), 10);
  const FrameGeometry pad(480, 640, 256, 320, FitMode::kPad);
  EXPECT_EQ(pad.resized_height(), 240);
  EXPECT_EQ(pad.resized_width(), 320);
  EXPECT_EQ(pad.offset_top(), -8);
  EXPECT_EQ(pad.offset_left(), 0);
  const auto K = pad.to_network(data::Intrinsics{500.0, 500.0, 319.5, 239.5});
  EXPECT_DOUBLE_EQ(K.fx, 250.0);
  EXPECT_DOUBLE_EQ(K.cx, 159.5);
  EXPECT_DOUBLE_EQ(K.cy, 127.5);  // (239.5 + 0.5) / 2 - 0.5 + 8
  // An odd padding: the extra column goes to the left (offsets are floored).
  const FrameGeometry odd_pad(100, 320, 52, 321, FitMode::kPad);
  EXPECT_EQ(odd_pad.resized_height(), 52);
  EXPECT_EQ(odd_pad.resized_width(), 166);
  EXPECT_EQ(odd_pad.offset_left(), -78);  // 78 columns on the left, 77 on the right
}

TEST(FrameGeometry, IdentityIsExact) {
  for (const auto mode : {FitMode::kCrop, FitMode::kPad}) {
    const FrameGeometry geometry(64, 80, 64, 80, mode);
    EXPECT_TRUE(geometry.identity());
    EXPECT_EQ(geometry.scale_x(), 1.0);
    EXPECT_EQ(geometry.scale_y(), 1.0);
    EXPECT_EQ(geometry.offset_top(), 0);
    EXPECT_EQ(geometry.offset_left(), 0);
    const data::Intrinsics K{70.1, 70.3, 39.7, 31.2};
    EXPECT_EQ(geometry.to_network(K), K);
    EXPECT_EQ(geometry.to_network(12.25, 3.5), std::make_pair(12.25, 3.5));
    EXPECT_EQ(geometry.to_input(12.25, 3.5), std::make_pair(12.25, 3.5));

    torch::manual_seed(1);
    const auto rgb = torch::rand({3, 64, 80});
    EXPECT_TRUE(torch::equal(geometry.rgb_to_network(rgb), rgb));
    auto sparse_mm = torch::rand({1, 64, 80}) * 100.0f;
    sparse_mm.masked_fill_(sparse_mm < 70.0f, 0.0f);
    EXPECT_TRUE(torch::equal(geometry.sparse_to_network(sparse_mm), sparse_mm));
    const auto dense_mm = torch::rand({1, 64, 80}) * 100.0f;
    const auto restored = geometry.depth_to_input(dense_mm);
    EXPECT_TRUE(torch::equal(restored.depth_mm, dense_mm));
    EXPECT_TRUE(restored.valid.all().item<bool>());
    EXPECT_TRUE(geometry.network_support().all().item<bool>());
  }
}

TEST(FrameGeometry, UnitScaleCropIsASlice) {
  const FrameGeometry geometry(40, 50, 40, 44, FitMode::kCrop);
  ASSERT_EQ(geometry.resized_width(), 50);
  ASSERT_EQ(geometry.offset_left(), 3);
  torch::manual_seed(2);
  const auto rgb = torch::rand({3, 40, 50});
  EXPECT_TRUE(torch::equal(geometry.rgb_to_network(rgb), rgb.slice(2, 3, 47)));
  auto sparse_mm = torch::rand({1, 40, 50}) * 100.0f;
  sparse_mm.masked_fill_(sparse_mm < 50.0f, 0.0f);
  EXPECT_TRUE(torch::equal(geometry.sparse_to_network(sparse_mm), sparse_mm.slice(2, 3, 47)));
  const auto dense_mm = torch::rand({1, 40, 44}) * 100.0f;
  const auto restored = geometry.depth_to_input(dense_mm);
  EXPECT_TRUE(torch::equal(restored.depth_mm.slice(2, 3, 47), dense_mm));
  EXPECT_FALSE(restored.valid.slice(2, 0, 3).any().item<bool>());
  EXPECT_FALSE(restored.valid.slice(2, 47, 50).any().item<bool>());
  EXPECT_TRUE(restored.valid.slice(2, 3, 47).all().item<bool>());
}

TEST(FrameGeometry, ShrinkingAntialiases) {
  // Columns alternating 0 / 1, shrunk by 3: bilinear alone would read single columns (0 or 1);
  // averaging over the footprint gives about 0.5.
  const FrameGeometry geometry(96, 96, 32, 32, FitMode::kCrop);
  const auto stripes =
      (torch::arange(96) % 2).to(torch::kFloat).view({1, 1, -1}).expand({3, 96, 96});
  const auto network_rgb = geometry.rgb_to_network(stripes.contiguous());
  const auto interior = network_rgb.slice(2, 2, 30);
  EXPECT_GT(interior.min().item<float>(), 0.3f);
  EXPECT_LT(interior.max().item<float>(), 0.7f);
}

TEST(FrameGeometry, NearestDepthWinsOnCollisions) {
  // 1080 x 1350 -> 256 x 320 scales by 0.237: input columns and rows 0..3 all land on network
  // pixel (0, 0).
  const FrameGeometry geometry(1080, 1350, 256, 320, FitMode::kCrop);
  for (int flip = 0; flip < 2; ++flip) {
    auto sparse_mm = torch::zeros({1, 1080, 1350});
    const std::vector<float> depths = {50.0f, 20.0f, 30.0f, 40.0f};
    for (int i = 0; i < 4; ++i) sparse_mm[0][i % 2][i / 2 + 2] = depths[flip ? 3 - i : i];
    // Invalid values on the same network pixel are ignored.
    sparse_mm[0][3][3] = -5.0f;
    sparse_mm[0][3][0] = std::numeric_limits<float>::quiet_NaN();
    sparse_mm[0][2][2] = 1e-5f;
    const auto network_mm = geometry.sparse_to_network(sparse_mm);
    EXPECT_EQ(network_mm[0][0][0].item<float>(), 20.0f);
    EXPECT_EQ(torch::count_nonzero(network_mm).item<int64_t>(), 1);
  }
}

TEST(FrameGeometry, SamplesOutsideTheCropAreDropped) {
  const FrameGeometry geometry(480, 640, 256, 320,
                               FitMode::kCrop);  // cuts input columns 0..18, 619..
  auto sparse_mm = torch::zeros({1, 480, 640});
  sparse_mm.slice(2, 0, 18).fill_(5.0f);
  sparse_mm.slice(2, 622, 640).fill_(6.0f);
  EXPECT_EQ(torch::count_nonzero(geometry.sparse_to_network(sparse_mm)).item<int64_t>(), 0);
  sparse_mm[0][100][20] = 7.0f;
  EXPECT_EQ(torch::count_nonzero(geometry.sparse_to_network(sparse_mm)).item<int64_t>(), 1);
}

TEST(FrameGeometry, RejectsBadSizes) {
  EXPECT_THROW(FrameGeometry(0, 640, 256, 320, FitMode::kCrop), InputError);
  EXPECT_THROW(FrameGeometry(480, -1, 256, 320, FitMode::kCrop), InputError);
  EXPECT_THROW(FrameGeometry(480, 640, 0, 320, FitMode::kPad), InputError);
  EXPECT_THROW(FrameGeometry(480, 640, 256, 0, FitMode::kPad), InputError);
}

TEST(FrameGeometry, RejectsTensorsOfTheWrongSize) {
  const FrameGeometry geometry(48, 64, 32, 40, FitMode::kCrop);
  const auto message_of = [](const auto& call) -> std::string {
    try {
      call();
    } catch (const InputError& e) {
      return e.what();
    }
    return "no InputError";
  };
  EXPECT_NE(message_of([&] {
              geometry.rgb_to_network(torch::zeros({3, 48, 65}));
            }).find("rgb"),
            std::string::npos);
  EXPECT_THROW(geometry.rgb_to_network(torch::zeros({1, 48, 64})), InputError);
  EXPECT_THROW(geometry.rgb_to_network(torch::zeros({48, 64, 3})), InputError);
  EXPECT_THROW(geometry.rgb_to_network(torch::zeros({3, 48, 64}, torch::kUInt8)), InputError);
  EXPECT_THROW(geometry.rgb_to_network(torch::Tensor()), InputError);
  const auto sparse_message = message_of([&] {
    geometry.sparse_to_network(torch::zeros({48, 64}));
  });
  EXPECT_NE(sparse_message.find("sparse depth"), std::string::npos) << sparse_message;
  EXPECT_NE(sparse_message.find("[48, 64]"), std::string::npos) << sparse_message;
  EXPECT_THROW(geometry.sparse_to_network(torch::zeros({1, 32, 40})), InputError);
  EXPECT_THROW(geometry.depth_to_input(torch::zeros({1, 48, 64})), InputError);
  EXPECT_NE(message_of([&] {
              geometry.depth_to_input(torch::zeros({1, 32, 41}));
            }).find("network depth"),
            std::string::npos);
}

}  // namespace
}  // namespace endoddc::pipeline
