// The classical baselines on a rendered colon frame: dense, finite, exact at the samples and far
// better than a constant.
#include <gtest/gtest.h>

#include <cstdio>
#include <string>

#include "endoddc/common/depth_constants.h"
#include "endoddc/data/baselines.h"
#include "endoddc/data/random.h"
#include "endoddc/data/sparse_sampling.h"
#include "endoddc/synthetic/synthetic_colon.h"

namespace endoddc::synthetic {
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

// Both baselines on a 256 x 320 synthetic frame with the reference's 500 uniform points.
TEST(Baselines, DenseFiniteDepthOnASyntheticFrame) {
  ColonSceneOptions scene;
  scene.length_mm = 260.0;
  const SyntheticColon colon(scene, 2024);
  const auto frame = colon.render(colon.path_pose({}, 15), ColonRenderOptions{});
  const auto sample = to_depth_sample(frame, "baseline");
  data::Rng rng(43);
  const auto sparse = data::sample_uniform(sample.gt_depth_mm, 500, rng);
  ASSERT_EQ((sparse > 0).sum().item<int64_t>(), 500);

  const auto nearest = data::nearest_fill(sparse);
  const auto ipb = data::ip_basic_fill(sparse);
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
}  // namespace endoddc::synthetic
