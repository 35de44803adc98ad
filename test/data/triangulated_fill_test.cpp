// Linear interpolation over the samples' Delaunay triangles: exact on planes inside their hull,
// nothing outside it, and closer than nearest fill between dense samples of a curved surface.
#include "endoddc/data/triangulated_fill.h"

#include <gtest/gtest.h>

#include <cmath>
#include <utility>
#include <vector>

#include "endoddc/data/baselines.h"
#include "endoddc/data/random.h"
#include "endoddc/data/sparse_sampling.h"

namespace endoddc::data {
namespace {

constexpr int64_t kHeight = 48, kWidth = 64;

torch::Tensor plane_mm() {
  const auto y = torch::arange(kHeight, torch::kFloat).view({kHeight, 1});
  const auto x = torch::arange(kWidth, torch::kFloat).view({1, kWidth});
  return (30.0 + 0.4 * x - 0.25 * y).unsqueeze(0).contiguous();
}

torch::Tensor bowl_mm() {
  const auto y = torch::arange(kHeight, torch::kFloat).view({kHeight, 1}) - kHeight / 2.0;
  const auto x = torch::arange(kWidth, torch::kFloat).view({1, kWidth}) - kWidth / 2.0;
  return (40.0 + 0.02 * (x * x + y * y)).unsqueeze(0).contiguous();
}

TEST(TriangulatedFill, APlaneIsReproducedInsideTheHullAndNothingIsClaimedOutsideIt) {
  const auto plane = plane_mm();
  // Four corners of an inner rectangle and a few points inside it.
  auto mask = torch::zeros({1, kHeight, kWidth}, torch::kBool);
  for (auto [y, x] : std::vector<std::pair<int, int>>{{10, 10}, {10, 50}, {40, 10}, {40, 50}, {25, 30}, {15, 40}}) {
    mask[0][y][x] = true;
  }
  const auto fill = triangulated_fill(plane, mask);
  ASSERT_EQ(fill.value.sizes(), plane.sizes());
  // Inside the rectangle every pixel is covered and on the plane; outside it none is.
  const auto inside = fill.covered[0].slice(0, 10, 41).slice(1, 10, 51);
  EXPECT_TRUE(inside.all().item<bool>());
  EXPECT_EQ(fill.covered.sum().item<int64_t>(), 31 * 41);
  EXPECT_LT((fill.value - plane).abs().masked_select(fill.covered).max().item<double>(), 1e-3);
  EXPECT_EQ(fill.value.masked_select(fill.covered.logical_not()).abs().max().item<double>(), 0.0);
  // Samples keep their values and have no triangle size of their own; covered pixels have one.
  EXPECT_TRUE(torch::equal(fill.value.masked_select(mask), plane.masked_select(mask)));
  EXPECT_EQ(fill.edge_px.masked_select(mask).abs().max().item<double>(), 0.0);
  EXPECT_GT(fill.edge_px.masked_select(fill.covered & mask.logical_not()).min().item<double>(), 10.0);
}

TEST(TriangulatedFill, PastTheHullTheNearestSampleAndTwiceItsDistanceCarryOn) {
  const auto plane = plane_mm();
  auto mask = torch::zeros({1, kHeight, kWidth}, torch::kBool);
  for (auto [y, x] : std::vector<std::pair<int, int>>{{10, 10}, {10, 50}, {40, 10}, {40, 50}, {25, 30}}) mask[0][y][x] = true;
  const auto fill = triangulated_fill(plane, mask);
  // Inside, the interpolation and the triangle's size; at the samples, their values and 0.
  EXPECT_TRUE(torch::equal(fill.extended.masked_select(fill.covered), fill.value.masked_select(fill.covered)));
  EXPECT_TRUE(torch::equal(fill.resolution_px.masked_select(fill.covered), fill.edge_px.masked_select(fill.covered)));
  // Outside, nearest fill, and twice the distance to the nearest sample: (25, 60) is 10 px right
  // of the rectangle's edge at x = 50 and 15 px from its corners; (0, 0) is 10 sqrt(2) from (10, 10).
  const auto outside = fill.covered.logical_not();
  EXPECT_TRUE(torch::equal(fill.extended.masked_select(outside), nearest_fill(plane * mask).masked_select(outside)));
  EXPECT_NEAR(fill.resolution_px[0][25][60].item<double>(), 2.0 * std::sqrt(10.0 * 10.0 + 15.0 * 15.0), 1.0);
  EXPECT_NEAR(fill.resolution_px[0][0][0].item<double>(), 2.0 * std::sqrt(200.0), 1.0);
  EXPECT_FLOAT_EQ(fill.extended[0][0][0].item<float>(), plane[0][10][10].item<float>());
  // Without samples nothing is resolved: zero depth, infinite size.
  const auto empty = triangulated_fill(plane, torch::zeros_like(mask));
  EXPECT_EQ(empty.extended.abs().sum().item<double>(), 0.0);
  EXPECT_TRUE(torch::isinf(empty.resolution_px).all().item<bool>());
}

TEST(TriangulatedFill, FewerThanThreeOrCollinearSamplesCoverOnlyThemselves) {
  const auto plane = plane_mm();
  auto two = torch::zeros({1, kHeight, kWidth}, torch::kBool);
  two[0][5][5] = true;
  two[0][30][40] = true;
  EXPECT_TRUE(torch::equal(triangulated_fill(plane, two).covered, two));
  auto row = torch::zeros({1, kHeight, kWidth}, torch::kBool);
  row[0][20].slice(0, 5, 60, 5).fill_(true);
  EXPECT_TRUE(torch::equal(triangulated_fill(plane, row).covered, row));
  EXPECT_FALSE(triangulated_fill(plane, torch::zeros_like(two)).covered.any().item<bool>());
}

TEST(LinearFill, BeatsNearestFillBetweenDenseSamplesAndIsNearestFillOutsideTheirHull) {
  const auto bowl = bowl_mm();
  Rng rng(7);
  const auto sparse = sample_uniform(bowl, 400, rng);
  const auto linear = linear_fill(sparse);
  const auto nearest = nearest_fill(sparse);
  EXPECT_TRUE(torch::all(linear > 0).item<bool>());
  const double linear_mae = (linear - bowl).abs().mean().item<double>();
  const double nearest_mae = (nearest - bowl).abs().mean().item<double>();
  EXPECT_LT(linear_mae, 0.5 * nearest_mae) << linear_mae << " vs " << nearest_mae;
  const auto hull = triangulated_fill(sparse, sparse > 0).covered;
  ASSERT_GT(hull.logical_not().sum().item<int64_t>(), 0);
  EXPECT_TRUE(torch::equal(linear.masked_select(hull.logical_not()), nearest.masked_select(hull.logical_not())));
  // Without samples, all zero like the other fills.
  EXPECT_EQ(linear_fill(torch::zeros_like(bowl)).abs().sum().item<double>(), 0.0);
}

}  // namespace
}  // namespace endoddc::data
