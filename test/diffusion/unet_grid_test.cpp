#include "endoddc/diffusion/unet_grid.h"

#include <gtest/gtest.h>

#include <set>
#include <stdexcept>

namespace endoddc::diffusion {
namespace {

using diffusion::DiffusionGrid;

// value = row * 1000 + column, so a resampled map tells which source pixel each position came from.
torch::Tensor index_map(int64_t h, int64_t w) {
  const auto rows = torch::arange(h, torch::kFloat64).unsqueeze(1) * 1000;
  const auto cols = torch::arange(w, torch::kFloat64).unsqueeze(0);
  return (rows + cols).reshape({1, 1, h, w});
}

// Legacy nearest: source index = floor(dst_index * src_size / dst_size).
int64_t nearest_source(int64_t dst, int64_t src_size, int64_t dst_size) { return dst * src_size / dst_size; }

TEST(UnetGrid, OfficialGridIsALegacyNearestRoundTrip) {
  const UnetGrid grid(diffusion::DiffusionGrid::kOfficial, 57, 76, 8, 64, 64);
  EXPECT_EQ(grid.height(), 64);
  EXPECT_EQ(grid.width(), 64);
  const auto native = index_map(57, 76);
  const auto on_grid = grid.to_grid(native);
  ASSERT_EQ(on_grid.sizes(), torch::IntArrayRef({1, 1, 64, 64}));
  auto g = on_grid.accessor<double, 4>();
  for (int64_t i = 0; i < 64; ++i) {
    for (int64_t j = 0; j < 64; ++j) {
      ASSERT_EQ(g[0][0][i][j], nearest_source(i, 57, 64) * 1000 + nearest_source(j, 76, 64)) << i << "," << j;
    }
  }
  const auto back = grid.to_native(on_grid);
  ASSERT_EQ(back.sizes(), native.sizes());
  auto r = back.accessor<double, 4>();
  int64_t fixed = 0;
  std::set<int64_t> kept_columns;
  for (int64_t i = 0; i < 57; ++i) {
    for (int64_t j = 0; j < 76; ++j) {
      const int64_t row = nearest_source(nearest_source(i, 64, 57), 57, 64);
      const int64_t col = nearest_source(nearest_source(j, 64, 76), 76, 64);
      ASSERT_EQ(r[0][0][i][j], row * 1000 + col) << i << "," << j;
      fixed += (row == i && col == j) ? 1 : 0;
      kept_columns.insert(col);
    }
  }
  // NETWORK.md §9.4: not an identity; 12 of the 76 columns never come back.
  EXPECT_LT(fixed, 57 * 76 / 100);
  EXPECT_EQ(kept_columns.size(), 64u);
}

TEST(UnetGrid, NativeGridReplicatePadsAndCropsBackExactly) {
  const UnetGrid grid(diffusion::DiffusionGrid::kNative, 57, 76, 8, 64, 64);
  EXPECT_EQ(grid.height(), 64);
  EXPECT_EQ(grid.width(), 80);
  torch::manual_seed(1);
  const auto native = torch::randn({2, 3, 57, 76});
  const auto padded = grid.to_grid(native);
  ASSERT_EQ(padded.sizes(), torch::IntArrayRef({2, 3, 64, 80}));
  EXPECT_TRUE(torch::equal(padded.slice(2, 0, 57).slice(3, 0, 76), native));
  // Right and bottom padding repeat the last column / row / corner.
  EXPECT_TRUE(torch::equal(padded.select(3, 79).slice(2, 0, 57), native.select(3, 75)));
  EXPECT_TRUE(torch::equal(padded.select(2, 63).slice(2, 0, 76), native.select(2, 56)));
  EXPECT_TRUE(torch::equal(padded.select(2, 60).select(2, 78), native.select(2, 56).select(2, 75)));
  const auto back = grid.to_native(padded);
  ASSERT_EQ(back.sizes(), native.sizes());
  EXPECT_TRUE(torch::equal(back, native));
}

TEST(UnetGrid, NativeGridLeavesAlignedSizesAlone) {
  const UnetGrid grid(diffusion::DiffusionGrid::kNative, 64, 80, 8, 64, 64);
  EXPECT_EQ(grid.height(), 64);
  EXPECT_EQ(grid.width(), 80);
  const auto x = torch::randn({1, 1, 64, 80});
  EXPECT_TRUE(torch::equal(grid.to_native(grid.to_grid(x)), x));
}

TEST(UnetGrid, OfficialGridKeepsMatchingSizes) {
  const UnetGrid grid(diffusion::DiffusionGrid::kOfficial, 64, 64, 8, 64, 64);
  const auto x = torch::randn({1, 1, 64, 64});
  EXPECT_TRUE(torch::equal(grid.to_native(grid.to_grid(x)), x));
}

TEST(UnetGrid, RejectsBadSizes) {
  EXPECT_THROW(UnetGrid(diffusion::DiffusionGrid::kOfficial, 57, 76, 8, 60, 64), std::invalid_argument);
  EXPECT_THROW(UnetGrid(diffusion::DiffusionGrid::kNative, 0, 76, 8, 64, 64), std::invalid_argument);
  const UnetGrid grid(diffusion::DiffusionGrid::kNative, 57, 76, 8, 64, 64);
  EXPECT_THROW(grid.to_grid(torch::zeros({1, 1, 56, 76})), c10::Error);
  EXPECT_THROW(grid.to_native(torch::zeros({1, 1, 57, 76})), c10::Error);
}

}  // namespace
}  // namespace endoddc::diffusion
