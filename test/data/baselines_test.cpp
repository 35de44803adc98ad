#include "endoddc/data/baselines.h"

#include <gtest/gtest.h>

#include "endoddc/data/sparse_sampling.h"

namespace endoddc::data {
namespace {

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

}  // namespace
}  // namespace endoddc::data
