// The samples' detail finer than a network pixel: carried where the samples are dense enough to
// have it, nothing added where they are sparse, nothing to add at the network's own resolution.
#include "endoddc/pipeline/fine_detail.h"

#include <gtest/gtest.h>

#include <cmath>

#include "endoddc/data/baselines.h"
#include "endoddc/data/random.h"
#include "endoddc/data/sparse_sampling.h"
#include "endoddc/io/config_error.h"

namespace endoddc::pipeline {
namespace {

constexpr int64_t kHeight = 64, kWidth = 80;  // the camera; the network runs at half of it

// A wall with ridges one camera pixel wide: detail a half-resolution network cannot hold.
torch::Tensor ridged_wall_mm() {
  const auto y = torch::arange(kHeight, torch::kFloat).view({kHeight, 1});
  const auto x = torch::arange(kWidth, torch::kFloat).view({1, kWidth});
  return (40.0 + 0.1 * x + 0.05 * y + 1.5 * torch::remainder(x, 2.0)).unsqueeze(0).contiguous();
}

double mae(const torch::Tensor& a, const torch::Tensor& b) { return (a - b).abs().mean().item<double>(); }

// What a network that reproduces its own grid's fill perfectly returns on the camera grid.
FrameGeometry::InputDepth network_of(const FrameGeometry& geometry, const torch::Tensor& sparse) {
  return geometry.depth_to_input(data::nearest_fill(geometry.sparse_to_network(sparse)));
}

TEST(FineDetail, DenseSamplesKeepTheirDetailSparseOnesAddNothing) {
  const FrameGeometry geometry(kHeight, kWidth, kHeight / 2, kWidth / 2, FitMode::kCrop);
  const auto gt = ridged_wall_mm();
  FineDetailOptions options;
  options.enabled = true;

  // Every pixel measured: the network's grid kept one sample in four; the detail step restores
  // the rest exactly.
  const auto network = network_of(geometry, gt);
  const auto full = add_fine_detail(network.depth_mm, network.valid, gt, geometry.sparse_to_network(gt), geometry, options);
  EXPECT_GT(mae(network.depth_mm, gt), 0.5);
  EXPECT_LT(mae(full, gt), 1e-4);

  // Half the pixels measured: most unmeasured pixels have a sample next to them; the output is
  // closer to the truth than the network's, and with a whole network pixel's reach (scale 1) as
  // close as nearest fill on the camera grid.
  data::Rng rng(3);
  const auto dense = data::sample_uniform(gt, kHeight * kWidth / 2, rng);
  const auto dense_network = network_of(geometry, dense);
  const auto with_detail = add_fine_detail(dense_network.depth_mm, dense_network.valid, dense,
                                           geometry.sparse_to_network(dense), geometry, options);
  EXPECT_LT(mae(with_detail, gt), 0.8 * mae(dense_network.depth_mm, gt));
  FineDetailOptions whole_pixel = options;
  whole_pixel.scale = 1.0;
  const auto wider = add_fine_detail(dense_network.depth_mm, dense_network.valid, dense,
                                     geometry.sparse_to_network(dense), geometry, whole_pixel);
  EXPECT_LT(mae(wider, gt), mae(with_detail, gt));
  EXPECT_LT(mae(wider, gt), 1.05 * mae(data::nearest_fill(dense), gt));

  // Ten samples, tens of pixels apart: pixels far from every sample are left as they were.
  const auto sparse = data::sample_uniform(gt, 10, rng);
  const auto sparse_network = network_of(geometry, sparse);
  const auto unchanged = add_fine_detail(sparse_network.depth_mm, sparse_network.valid, sparse,
                                         geometry.sparse_to_network(sparse), geometry, options);
  const auto far = data::nearest_fill_and_distance(sparse).distance_px > 10.0;
  ASSERT_GT(far.sum().item<int64_t>(), kHeight * kWidth / 2);
  EXPECT_LT((unchanged - sparse_network.depth_mm).abs().masked_select(far).max().item<double>(), 1e-3);
  // Invalid pixels are never touched, and a frame without samples is returned as it came.
  const auto none = torch::zeros_like(gt);
  EXPECT_TRUE(torch::equal(add_fine_detail(network.depth_mm, network.valid, none, geometry.sparse_to_network(none),
                                           geometry, options),
                           network.depth_mm));
}

TEST(FineDetail, AtTheNetworksOwnResolutionThereIsNothingToAdd) {
  const FrameGeometry geometry(kHeight, kWidth, kHeight, kWidth, FitMode::kCrop);
  const auto gt = ridged_wall_mm();
  data::Rng rng(5);
  const auto sparse = data::sample_uniform(gt, 500, rng);
  const auto depth = gt + 2.0;
  const auto valid = torch::ones_like(gt, torch::kBool);
  FineDetailOptions options;
  EXPECT_TRUE(torch::allclose(add_fine_detail(depth, valid, sparse, geometry.sparse_to_network(sparse), geometry, options),
                              depth));
  options.scale = 0.0;
  EXPECT_THROW(options.validate(), io::ConfigError);
}

TEST(NearestFillAndDistance, TheDistanceIsZeroAtTheSamplesAndGrowsAwayFromThem) {
  auto sparse = torch::zeros({1, 9, 9});
  sparse.index_put_({0, 4, 4}, 30.0f);
  const auto both = data::nearest_fill_and_distance(sparse);
  const auto& d = both.distance_px;
  EXPECT_EQ(d[0][4][4].item<float>(), 0.0f);
  EXPECT_NEAR(d[0][4][7].item<float>(), 3.0f, 1e-3);
  EXPECT_NEAR(d[0][0][0].item<float>(), 4.0f * std::sqrt(2.0f), 0.1);  // the 5x5 mask's Euclidean estimate
  EXPECT_TRUE(std::isinf(data::nearest_fill_and_distance(torch::zeros({1, 3, 3})).distance_px[0][1][1].item<float>()));
}

}  // namespace
}  // namespace endoddc::pipeline
