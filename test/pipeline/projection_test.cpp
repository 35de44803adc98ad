// Pinhole projection and back-projection: analytic surfaces, round trips, visibility, bad input.
#include "endoddc/pipeline/projection.h"

#include <cmath>
#include <limits>
#include <utility>
#include <vector>

#include <gtest/gtest.h>
#include <torch/torch.h>

#include "endoddc/pipeline/input_error.h"

namespace endoddc::pipeline {
namespace {

constexpr int64_t kHeight = 96;
constexpr int64_t kWidth = 120;
const data::Intrinsics kK{110.0, 108.0, 61.3, 46.8};
constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

// Per-pixel ray directions (x/z, y/z), float64: [H,W] each.
std::pair<torch::Tensor, torch::Tensor> ray_slopes() {
  const auto u = torch::arange(kWidth, torch::kDouble).view({1, -1}).expand({kHeight, -1});
  const auto v = torch::arange(kHeight, torch::kDouble).view({-1, 1}).expand({-1, kWidth});
  return {(u - kK.cx) / kK.fx, (v - kK.cy) / kK.fy};
}

// Depth (z, mm) of the sphere |P - centre| = radius seen through kK; 0 where a ray misses it.
torch::Tensor sphere_depth(double cx, double cy, double cz, double radius) {
  const auto [rx, ry] = ray_slopes();
  // |t d - c|^2 = r^2 with d = (rx, ry, 1): a t^2 - 2 b t + c = 0, nearest root t = z.
  const auto a = rx * rx + ry * ry + 1.0;
  const auto b = rx * cx + ry * cy + cz;
  const double c = cx * cx + cy * cy + cz * cz - radius * radius;
  const auto discriminant = b * b - a * c;
  const auto t = (b - discriminant.clamp_min(0).sqrt()) / a;
  return torch::where(discriminant > 0, t, torch::zeros_like(t)).to(torch::kFloat);
}

TEST(BackProject, FrontoParallelPlane) {
  const auto depth_mm = torch::full({kHeight, kWidth}, 40.0f);
  const auto cloud = back_project(depth_mm, kK);
  ASSERT_EQ(cloud.sizes(), (std::vector<int64_t>{kHeight, kWidth, 3}));
  ASSERT_EQ(cloud.scalar_type(), torch::kFloat);
  const auto [rx, ry] = ray_slopes();
  EXPECT_TRUE(torch::allclose(cloud.select(2, 0).to(torch::kDouble), 40.0 * rx, 1e-6, 1e-4));
  EXPECT_TRUE(torch::allclose(cloud.select(2, 1).to(torch::kDouble), 40.0 * ry, 1e-6, 1e-4));
  EXPECT_TRUE(torch::equal(cloud.select(2, 2), depth_mm));
  // Pixel (row 10, column 20) explicitly.
  EXPECT_NEAR(cloud[10][20][0].item<float>(), (20 - kK.cx) * 40.0 / kK.fx, 1e-4);
  EXPECT_NEAR(cloud[10][20][1].item<float>(), (10 - kK.cy) * 40.0 / kK.fy, 1e-4);
}

TEST(BackProject, TiltedPlane) {
  // z = z0 + a x + b y: along the ray (rx, ry, 1), z = z0 / (1 - a rx - b ry).
  const double z0 = 50.0, a = 0.3, b = -0.2;
  const auto [rx, ry] = ray_slopes();
  const auto depth_mm = (z0 / (1.0 - a * rx - b * ry)).to(torch::kFloat);
  const auto cloud = back_project(depth_mm, kK).to(torch::kDouble);
  const auto x = cloud.select(2, 0), y = cloud.select(2, 1), z = cloud.select(2, 2);
  const auto residual = (z - a * x - b * y - z0).abs() / z0;
  EXPECT_LT(residual.max().item<double>(), 1e-5);
}

TEST(BackProject, SpherePointsLieOnTheSphere) {
  const double cx = 5.0, cy = -3.0, cz = 80.0, radius = 30.0;
  const auto depth_mm = sphere_depth(cx, cy, cz, radius);
  const auto hits = depth_mm > 0;
  ASSERT_GT(hits.sum().item<int64_t>(), kHeight * kWidth / 4);
  ASSERT_LT(hits.sum().item<int64_t>(), kHeight * kWidth);  // the silhouette is in view
  const auto points = back_project_valid(depth_mm, kK).to(torch::kDouble);  // [N,3]
  ASSERT_EQ(points.size(0), hits.sum().item<int64_t>());
  const auto centre = torch::tensor({cx, cy, cz}, torch::kDouble);
  const auto distance = (points - centre).norm(2, 1);
  EXPECT_LT(((distance - radius).abs() / radius).max().item<double>(), 1e-3);
  // The visible side: every point is nearer than the centre.
  EXPECT_LT(points.select(1, 2).max().item<double>(), cz);
}

TEST(BackProject, InvalidPixelsAreNaN) {
  auto depth_mm = torch::full({kHeight, kWidth}, 30.0f);
  depth_mm[0][0] = 0.0f;
  depth_mm[1][2] = -4.0f;
  depth_mm[3][4] = kNaN;
  depth_mm[5][6] = std::numeric_limits<float>::infinity();
  const auto cloud = back_project(depth_mm, kK);
  const auto invalid = torch::isnan(cloud).all(2);  // [H,W]
  EXPECT_EQ(torch::isnan(cloud).any(2).sum().item<int64_t>(), 4);
  EXPECT_TRUE(invalid[0][0].item<bool>());
  EXPECT_TRUE(invalid[1][2].item<bool>());
  EXPECT_TRUE(invalid[3][4].item<bool>());
  EXPECT_TRUE(invalid[5][6].item<bool>());
  EXPECT_EQ(back_project_valid(depth_mm, kK).size(0), kHeight * kWidth - 4);
}

TEST(BackProject, ExplicitMaskAndRowMajorOrder) {
  const auto depth_mm =
      torch::arange(1, kHeight * kWidth + 1, torch::kFloat).view({kHeight, kWidth});
  auto valid = torch::zeros({kHeight, kWidth}, torch::kBool);
  valid[7][3] = true;
  valid[2][9] = true;
  valid[2][1] = true;
  const auto cloud = back_project(depth_mm, kK, valid);
  EXPECT_EQ(torch::isfinite(cloud).all(2).sum().item<int64_t>(), 3);
  const auto points = back_project_valid(depth_mm, kK, valid);
  ASSERT_EQ(points.sizes(), (std::vector<int64_t>{3, 3}));
  EXPECT_EQ(points[0][2].item<float>(), depth_mm[2][1].item<float>());
  EXPECT_EQ(points[1][2].item<float>(), depth_mm[2][9].item<float>());
  EXPECT_EQ(points[2][2].item<float>(), depth_mm[7][3].item<float>());
  EXPECT_NEAR(points[2][0].item<float>(), (3 - kK.cx) * depth_mm[7][3].item<float>() / kK.fx, 1e-2);
}

TEST(ProjectPoints, RoundTripReproducesTheDepth) {
  const auto depth_mm = sphere_depth(-4.0, 6.0, 70.0, 28.0);
  const auto valid = depth_mm > 0;
  const auto projected_mm = project_points(back_project_valid(depth_mm, kK), kK, kHeight, kWidth);
  ASSERT_EQ(projected_mm.sizes(), depth_mm.sizes());
  ASSERT_EQ(projected_mm.scalar_type(), torch::kFloat);
  EXPECT_TRUE(torch::equal(projected_mm > 0, valid));
  EXPECT_TRUE(torch::allclose(projected_mm, depth_mm, 1e-6, 0.0));
}

TEST(ProjectPoints, NearestPointWinsAPixel) {
  // Three points on the ray of pixel (row 20, column 30); the order must not matter.
  const double rx = (30 - kK.cx) / kK.fx, ry = (20 - kK.cy) / kK.fy;
  const auto on_ray = [&](double z) { return torch::tensor({rx * z, ry * z, z}, torch::kFloat); };
  auto points = torch::stack({on_ray(60.0), on_ray(25.0), on_ray(40.0)});
  for (int i = 0; i < 3; ++i) {
    const auto depth_mm = project_points(points, kK, kHeight, kWidth);
    EXPECT_FLOAT_EQ(depth_mm[20][30].item<float>(), 25.0f);
    EXPECT_EQ(torch::count_nonzero(depth_mm).item<int64_t>(), 1);
    points = points.roll(1, 0);
  }
}

TEST(ProjectPoints, PointsGoToTheNearestPixelCentre) {
  // u = fx x / z + cx = 10.4 -> column 10; 10.6 -> column 11; -0.4 -> column 0; -0.6 -> dropped.
  const auto at_column = [](double u, float z) {
    return torch::tensor({static_cast<float>((u - kK.cx) * z / kK.fx),
                          static_cast<float>((5 - kK.cy) * z / kK.fy), z});
  };
  const auto points = torch::stack(
      {at_column(10.4, 10.0f), at_column(20.6, 11.0f), at_column(-0.4, 12.0f),
       at_column(-0.6, 13.0f), at_column(kWidth - 0.6, 14.0f), at_column(kWidth - 0.4, 15.0f)});
  const auto depth_mm = project_points(points, kK, kHeight, kWidth);
  EXPECT_EQ(depth_mm[5][10].item<float>(), 10.0f);
  EXPECT_EQ(depth_mm[5][21].item<float>(), 11.0f);
  EXPECT_EQ(depth_mm[5][0].item<float>(), 12.0f);
  EXPECT_EQ(depth_mm[5][kWidth - 1].item<float>(), 14.0f);
  EXPECT_EQ(torch::count_nonzero(depth_mm).item<int64_t>(), 4);
}

TEST(ProjectPoints, IgnoresPointsBehindOutsideOrNotFinite) {
  const float inf = std::numeric_limits<float>::infinity();
  const auto points = torch::tensor({{0.0f, 0.0f, -10.0f},    // behind the camera
                                     {0.0f, 0.0f, 0.0f},      // at the camera centre
                                     {500.0f, 0.0f, 10.0f},   // right of the image
                                     {0.0f, -500.0f, 10.0f},  // above it
                                     {kNaN, 0.0f, 10.0f},
                                     {0.0f, 0.0f, kNaN},
                                     {inf, 0.0f, 10.0f},
                                     {0.0f, 0.0f, inf},
                                     {1e-30f, 0.0f, 1e-38f}});  // maps far outside
  const auto depth_mm = project_points(points, kK, kHeight, kWidth);
  EXPECT_EQ(torch::count_nonzero(depth_mm).item<int64_t>(), 0);
  // An empty cloud gives an empty image.
  EXPECT_EQ(torch::count_nonzero(project_points(torch::zeros({0, 3}), kK, kHeight, kWidth))
                .item<int64_t>(),
            0);
}

TEST(ProjectPoints, AcceptsDoublePoints) {
  const auto points = torch::tensor({{0.0, 0.0, 20.0}}, torch::kDouble);
  const auto depth_mm = project_points(points, kK, kHeight, kWidth);
  EXPECT_EQ(depth_mm.scalar_type(), torch::kFloat);
  EXPECT_EQ(depth_mm[47][61].item<float>(), 20.0f);  // (cx, cy) = (61.3, 46.8)
}

TEST(Projection, RejectsBadInput) {
  const auto points = torch::ones({4, 3});
  EXPECT_THROW(project_points(torch::ones({4, 2}), kK, kHeight, kWidth), InputError);
  EXPECT_THROW(project_points(torch::ones({12}), kK, kHeight, kWidth), InputError);
  EXPECT_THROW(project_points(torch::ones({4, 3}, torch::kInt), kK, kHeight, kWidth), InputError);
  EXPECT_THROW(project_points(torch::Tensor(), kK, kHeight, kWidth), InputError);
  EXPECT_THROW(project_points(points, kK, 0, kWidth), InputError);
  EXPECT_THROW(project_points(points, kK, kHeight, -1), InputError);
  EXPECT_THROW(project_points(points, data::Intrinsics{0.0, 100.0, 60.0, 40.0}, kHeight, kWidth),
               InputError);
  EXPECT_THROW(project_points(points, data::Intrinsics{100.0, 0.0, 60.0, 40.0}, kHeight, kWidth),
               InputError);

  const auto depth_mm = torch::ones({kHeight, kWidth});
  EXPECT_THROW(back_project(torch::ones({1, kHeight, kWidth}), kK), InputError);
  EXPECT_THROW(back_project(torch::ones({kHeight, kWidth}, torch::kLong), kK), InputError);
  EXPECT_THROW(back_project(torch::Tensor(), kK), InputError);
  EXPECT_THROW(back_project(depth_mm, data::Intrinsics{0.0, 0.0, 60.0, 40.0}), InputError);
  EXPECT_THROW(back_project(depth_mm, kK, torch::ones({kHeight, kWidth + 1}, torch::kBool)),
               InputError);
  EXPECT_THROW(back_project(depth_mm, kK, torch::ones({kHeight, kWidth})), InputError);  // not bool
  EXPECT_THROW(back_project_valid(depth_mm, data::Intrinsics{100.0, 0.0, 60.0, 40.0}), InputError);
  EXPECT_THROW(back_project_valid(torch::ones({kWidth}), kK), InputError);
}

}  // namespace
}  // namespace endoddc::pipeline
