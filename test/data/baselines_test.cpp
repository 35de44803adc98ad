#include "endoddc/data/baselines.h"

#include <cstdio>

#include <gtest/gtest.h>

#include "endoddc/data/sparse_sampling.h"
#include "endoddc/data/synthetic_colon.h"

namespace endoddc::data {
namespace {

double rmse(const torch::Tensor& pred, const torch::Tensor& gt) {
  const auto m = gt > kValidDepthThresholdMm;
  return torch::sqrt((pred.masked_select(m) - gt.masked_select(m)).pow(2).mean()).item<double>();
}

void expect_dense(const torch::Tensor& dense, const torch::Tensor& like) {
  EXPECT_EQ(dense.sizes(), like.sizes());
  EXPECT_EQ(dense.scalar_type(), torch::kFloat32);
  EXPECT_TRUE(torch::all(torch::isfinite(dense)).item<bool>());
  EXPECT_TRUE(torch::all(dense > 0).item<bool>());
}

TEST(Baselines, NearestFillCopiesTheNearestMeasurement) {
  auto sparse = torch::zeros({1, 5, 7});
  sparse[0][1][1] = 10.0f;
  sparse[0][3][6] = 20.0f;
  const auto dense = nearest_fill(sparse);
  expect_dense(dense, sparse);
  EXPECT_EQ(dense[0][1][1].item<float>(), 10.0f);
  EXPECT_EQ(dense[0][0][0].item<float>(), 10.0f);
  EXPECT_EQ(dense[0][4][6].item<float>(), 20.0f);
  EXPECT_EQ(dense[0][2][5].item<float>(), 20.0f);  // distance 1.41 to (3,6), 4.1 to (1,1)
  EXPECT_EQ(dense[0][2][2].item<float>(), 10.0f);
  EXPECT_TRUE(torch::all(nearest_fill(torch::zeros({1, 4, 4})) == 0).item<bool>());
}

TEST(Baselines, IpBasicFillsEverythingAndPrefersNearSurfaces) {
  // Two measurements side by side: the dilation in inverted depth lets the nearer win between them.
  auto sparse = torch::zeros({1, 20, 20});
  sparse[0][10][8] = 20.0f;
  sparse[0][10][11] = 60.0f;
  IpBasicOptions o;
  o.blur = IpBasicOptions::Blur::kNone;
  const auto dense = ip_basic_fill(sparse, o);
  expect_dense(dense, sparse);
  EXPECT_NEAR(dense[0][10][9].item<float>(), 20.0f, 1e-4);
  EXPECT_NEAR(dense[0][0][0].item<float>(), 20.0f, 1e-4);
  EXPECT_TRUE(torch::all(ip_basic_fill(torch::zeros({1, 4, 4})) == 0).item<bool>());
  auto too_deep = sparse.clone();
  too_deep[0][0][0] = 150.0f;
  EXPECT_ANY_THROW(ip_basic_fill(too_deep));
}

// Both baselines on a 256 x 320 synthetic frame with the reference's 500 uniform points.
TEST(Baselines, DenseFiniteDepthOnASyntheticFrame) {
  ColonSceneOptions scene;
  scene.length_mm = 260.0;
  const SyntheticColon colon(scene, 2024);
  const auto frame = colon.render(colon.path_pose({}, 15), ColonRenderOptions{});
  const auto sample = to_depth_sample(frame, "baseline");
  Rng rng(43);
  const auto sparse = sample_uniform(sample.gt_depth_mm, 500, rng);
  ASSERT_EQ((sparse > 0).sum().item<int64_t>(), 500);

  const auto nearest = nearest_fill(sparse);
  const auto ipb = ip_basic_fill(sparse);
  expect_dense(nearest, sparse);
  expect_dense(ipb, sparse);
  const auto m = sparse > 0;
  EXPECT_TRUE(torch::equal(nearest.masked_select(m), sparse.masked_select(m)));

  const double mean_depth = sample.gt_depth_mm.masked_select(sample.gt_depth_mm > 0).mean().item<double>();
  const double rmse_nearest = rmse(nearest, sample.gt_depth_mm);
  const double rmse_ipb = rmse(ipb, sample.gt_depth_mm);
  std::printf("[ baseline ] 256x320, 500 points, mean GT depth %.2f mm: RMSE nearest %.3f mm, IP-Basic %.3f mm\n",
              mean_depth, rmse_nearest, rmse_ipb);
  RecordProperty("rmse_nearest_mm", std::to_string(rmse_nearest));
  RecordProperty("rmse_ip_basic_mm", std::to_string(rmse_ipb));
  // A fill is far better than a constant at the mean depth, and worse than perfect.
  const double rmse_constant = rmse(torch::full_like(sparse, mean_depth), sample.gt_depth_mm);
  EXPECT_LT(rmse_nearest, 0.5 * rmse_constant);
  EXPECT_LT(rmse_ipb, 0.5 * rmse_constant);
  EXPECT_GT(rmse_nearest, 0.0);
}

}  // namespace
}  // namespace endoddc::data
