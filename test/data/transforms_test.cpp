#include "endoddc/data/transforms.h"

#include <cmath>

#include <gtest/gtest.h>

namespace endoddc::data {
namespace {

using Mat3 = std::array<std::array<double, 3>, 3>;
using V3 = std::array<double, 3>;

V3 map_point(const Mat3& m, const V3& v) {
  return {m[0][0] * v[0] + m[0][1] * v[1] + m[0][2] * v[2], m[1][0] * v[0] + m[1][1] * v[1] + m[1][2] * v[2],
          m[2][0] * v[0] + m[2][1] * v[1] + m[2][2] * v[2]};
}
Mat3 mul(const Mat3& a, const Mat3& b) {
  Mat3 r{};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      for (int k = 0; k < 3; ++k) r[i][j] += a[i][k] * b[k][j];
  return r;
}
Mat3 inverse_transpose(const Mat3& m) {
  const double det = m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) -
                     m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0]) +
                     m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
  Mat3 cof;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      const int i1 = (i + 1) % 3, i2 = (i + 2) % 3, j1 = (j + 1) % 3, j2 = (j + 2) % 3;
      cof[i][j] = (m[i1][j1] * m[i2][j2] - m[i1][j2] * m[i2][j1]) / det;
    }
  return cof;  // cofactor / det = inverse transpose
}
const Mat3 kIdentity{{{1, 0, 0}, {0, 1, 0}, {0, 0, 1}}};
const Mat3 kFlip{{{-1, 0, 0}, {0, 1, 0}, {0, 0, 1}}};
Mat3 roll(double deg) {
  const double a = deg * M_PI / 180.0, c = std::cos(a), s = std::sin(a);
  return {{{c, s, 0}, {-s, c, 0}, {0, 0, 1}}};
}
Mat3 shrink(double s) { return {{{1 / s, 0, 0}, {0, 1 / s, 0}, {0, 0, 1 / s}}}; }

// A tilted plane n.P = 1 seen by a camera K, with a colour blob and a depth bump (2 mm nearer)
// round the projection of one point M of the plane.
struct Scene {
  V3 plane{-0.3 / 40.0, 0.2 / 40.0, 1.0 / 40.0};  // z - 0.3 x + 0.2 y = 40
  V3 marker;
  double bump_mm = 2.0;
  double bump_radius_px = 4.0;
  double blob_sigma_px = 2.5;
  double background = 0.1;
};

double plane_depth(const V3& n, const Intrinsics& K, double u, double v) {
  const V3 d{(u - K.cx) / K.fx, (v - K.cy) / K.fy, 1.0};
  return 1.0 / (n[0] * d[0] + n[1] * d[1] + n[2] * d[2]);
}

std::array<double, 2> project(const V3& p, const Intrinsics& K) {
  return {K.fx * p[0] / p[2] + K.cx, K.fy * p[1] / p[2] + K.cy};
}

DepthSample make_sample(const Scene& sc, int64_t h, int64_t w, const Intrinsics& K) {
  DepthSample s;
  s.K = K;
  s.rgb = torch::full({3, h, w}, sc.background);
  s.gt_depth_mm = torch::zeros({1, h, w});
  s.sparse_depth_mm = torch::zeros({1, h, w});
  const auto m = project(sc.marker, K);
  auto rgb = s.rgb.accessor<float, 3>();
  auto gt = s.gt_depth_mm.accessor<float, 3>();
  auto sp = s.sparse_depth_mm.accessor<float, 3>();
  for (int64_t y = 0; y < h; ++y)
    for (int64_t x = 0; x < w; ++x) {
      const double r2 = (x - m[0]) * (x - m[0]) + (y - m[1]) * (y - m[1]);
      rgb[1][y][x] += static_cast<float>(0.8 * std::exp(-0.5 * r2 / (sc.blob_sigma_px * sc.blob_sigma_px)));
      rgb[0][y][x] = static_cast<float>(0.3 + 0.002 * x);
      double z = plane_depth(sc.plane, K, x, y);
      if (r2 <= sc.bump_radius_px * sc.bump_radius_px) z -= sc.bump_mm;
      gt[0][y][x] = static_cast<float>(z);
      if (x % 7 == 3 && y % 5 == 2) sp[0][y][x] = static_cast<float>(z);
    }
  return s;
}

// Checks the transformed sample against the scene mapped by P' = A P: the depth everywhere is
// the mapped plane's depth under the new K (away from the bump and the borders), and the colour
// blob's and the depth bump's centroids lie where the new K projects A M.
void expect_consistent(const Scene& sc, const DepthSample& out, const Mat3& A, double depth_tol_mm,
                       double pixel_tol = 0.35) {
  const auto& K = out.K;
  const V3 n = map_point(inverse_transpose(A), sc.plane);
  const V3 marker = map_point(A, sc.marker);
  const auto expected = project(marker, K);
  const double scale = marker[2] / sc.marker[2];
  const int64_t h = out.rgb.size(1), w = out.rgb.size(2);
  auto rgb = out.rgb.accessor<float, 3>();
  auto gt = out.gt_depth_mm.accessor<float, 3>();
  double cx = 0, cy = 0, cw = 0, bx = 0, by = 0, bn = 0, worst = 0, sum = 0;
  int64_t compared = 0;
  for (int64_t y = 0; y < h; ++y)
    for (int64_t x = 0; x < w; ++x) {
      const double g = rgb[1][y][x] - sc.background;
      if (g > 0.02) cx += g * x, cy += g * y, cw += g;
      const double z = gt[0][y][x];
      if (z <= 0) continue;
      const double plane = plane_depth(n, K, x, y);
      if (plane - z > 0.5 * sc.bump_mm * scale) {
        bx += x, by += y, ++bn;
        continue;
      }
      const double r = std::hypot(x - expected[0], y - expected[1]);
      if (r < sc.bump_radius_px * (w / 80.0) + 3) continue;
      worst = std::max(worst, std::abs(z - plane));
      sum += std::abs(z - plane);
      ++compared;
    }
  ASSERT_GT(cw, 0.0);
  ASSERT_GT(bn, 0.0);
  ASSERT_GT(compared, h * w / 2);
  EXPECT_NEAR(cx / cw, expected[0], pixel_tol) << "colour blob u";
  EXPECT_NEAR(cy / cw, expected[1], pixel_tol) << "colour blob v";
  // The bump is a disk of whole pixels: its centroid is off the true centre by up to 0.2 px
  // before any transform.
  EXPECT_NEAR(bx / bn, expected[0], pixel_tol + 0.2) << "depth bump u";
  EXPECT_NEAR(by / bn, expected[1], pixel_tol + 0.2) << "depth bump v";
  EXPECT_LT(worst, depth_tol_mm) << "largest depth error, mm";
  EXPECT_LT(sum / compared, 0.3 * depth_tol_mm) << "mean depth error, mm";
  // Sparse depth moves with the same geometry and keeps exact values: every measurement lies
  // on the mapped plane or bump.
  auto sp = out.sparse_depth_mm.accessor<float, 3>();
  for (int64_t y = 0; y < h; ++y)
    for (int64_t x = 0; x < w; ++x) {
      if (sp[0][y][x] == 0.0f) continue;
      const double plane = plane_depth(n, K, x, y);
      const double d = plane - sp[0][y][x];
      EXPECT_TRUE(std::abs(d) < depth_tol_mm || std::abs(d - sc.bump_mm * scale) < depth_tol_mm)
          << x << "," << y;
    }
}

class TransformTest : public ::testing::Test {
 protected:
  void SetUp() override {
    K_ = {70.0, 66.0, 38.3, 30.7};
    // M on the plane: the point seen at pixel (47.2, 24.6).
    const double u = 47.2, v = 24.6, z = plane_depth(sc_.plane, K_, u, v);
    sc_.marker = {z * (u - K_.cx) / K_.fx, z * (v - K_.cy) / K_.fy, z};
    sample_ = make_sample(sc_, 60, 80, K_);
  }
  Scene sc_;
  Intrinsics K_;
  DepthSample sample_;
};

// Nearest-neighbour resampling moves depth by up to about a pixel; the plane's slope is
// below 0.3 mm per pixel.
constexpr double kNearestTol = 0.35;

TEST_F(TransformTest, SourceIsConsistent) { expect_consistent(sc_, sample_, kIdentity, 1e-3, 0.05); }

TEST_F(TransformTest, ResizeUpAndDown) {
  expect_consistent(sc_, resize(sample_, 90, 120), kIdentity, kNearestTol);
  expect_consistent(sc_, resize(sample_, 45, 56), kIdentity, 2 * kNearestTol, 0.4);
  expect_consistent(sc_, resize(sample_, 90, 120, DepthInterpolation::kLinearValid), kIdentity, kNearestTol);
}

TEST_F(TransformTest, CropAndCenterCropWithPadding) {
  expect_consistent(sc_, crop(sample_, 5, 9, 40, 60), kIdentity, 1e-3, 0.05);
  const auto padded = center_crop(sample_, 64, 90);  // 4 rows and 10 columns of padding
  EXPECT_DOUBLE_EQ(padded.K.cx, K_.cx + 5);
  EXPECT_DOUBLE_EQ(padded.K.cy, K_.cy + 2);
  EXPECT_EQ(padded.gt_depth_mm[0][0][4].item<float>(), 0.0f);
  EXPECT_EQ(padded.rgb[1][1][2].item<float>(), 0.0f);
  expect_consistent(sc_, padded, kIdentity, 1e-3, 0.05);
}

TEST_F(TransformTest, CenterCropFollowsTorchvisionRounding) {
  // 60 -> 57: (60 - 57) / 2 = 1.5 rounds to 2 (half to even); 80 -> 75: 2.5 rounds to 2.
  const auto c = center_crop(sample_, 57, 75);
  EXPECT_DOUBLE_EQ(c.K.cy, K_.cy - 2);
  EXPECT_DOUBLE_EQ(c.K.cx, K_.cx - 2);
}

TEST_F(TransformTest, HorizontalFlipMirrorsX) {
  const auto f = hflip(sample_);
  EXPECT_DOUBLE_EQ(f.K.cx, 79 - K_.cx);
  expect_consistent(sc_, f, kFlip, 1e-3, 0.05);
}

TEST_F(TransformTest, RotationRollsTheCameraEvenWithUnequalFocalLengths) {
  expect_consistent(sc_, rotate(sample_, 7.0), roll(7.0), kNearestTol);
  expect_consistent(sc_, rotate(sample_, -4.0, /*linear_rgb=*/true), roll(-4.0), kNearestTol);
}

TEST_F(TransformTest, ScaleDividesDepth) {
  expect_consistent(sc_, scale_depth(sample_, 1.25), shrink(1.25), 1e-3, 0.05);
  expect_consistent(sc_, scale(sample_, 1.3), shrink(1.3), kNearestTol);
}

TEST_F(TransformTest, ColorJitterKeepsGeometry) {
  ColorJitter j;
  j.brightness = 1.2;
  j.contrast = 0.7;
  j.saturation = 1.3;
  j.order = {2, 0, 1};
  const auto out = color_jitter(sample_, j);
  EXPECT_TRUE(torch::equal(out.gt_depth_mm, sample_.gt_depth_mm));
  EXPECT_EQ(out.K, sample_.K);
  EXPECT_FALSE(torch::allclose(out.rgb, sample_.rgb));
  EXPECT_GE(out.rgb.min().item<float>(), 0.0f);
  EXPECT_LE(out.rgb.max().item<float>(), 1.0f);
  // Saturation 0 gives grey.
  ColorJitter grey;
  grey.saturation = 0.0;
  const auto g = color_jitter(sample_, grey);
  EXPECT_TRUE(torch::allclose(g.rgb[0], g.rgb[1], 1e-5, 1e-6));
}

TEST_F(TransformTest, TrainAugmentationComposesConsistently) {
  TrainAugmentationOptions o;
  o.short_side = 60;
  o.crop_height = 56;
  o.crop_width = 76;
  const TrainAugmentation aug(o);
  AugmentationDraw d;
  d.flip = true;
  d.angle_deg = 4.0;
  d.scale = 1.2;  // short side 72
  const auto out = aug.apply(sample_, d);
  ASSERT_EQ(out.rgb.size(1), 56);
  ASSERT_EQ(out.rgb.size(2), 76);
  // Flip first, then roll in the flipped camera, then shrink the scene.
  expect_consistent(sc_, out, mul(shrink(1.2), mul(roll(4.0), kFlip)), kNearestTol);
  // Random draws are reproducible and within the ranges.
  Rng a(5), b(5);
  const auto da = aug.draw(a), db = aug.draw(b);
  EXPECT_EQ(da.flip, db.flip);
  EXPECT_EQ(da.angle_deg, db.angle_deg);
  EXPECT_LE(std::abs(da.angle_deg), 5.0);
  EXPECT_GE(da.scale, 1.0);
  EXPECT_LT(da.scale, 1.5);
}

TEST_F(TransformTest, EvalPreprocessMatchesTheReferenceSizes) {
  // A 5:4 frame: 240 x 300 after the resize, 228 x 304 after the crop (2 padded columns each side).
  const auto big = make_sample(sc_, 108, 135, K_.resized(80, 60, 135, 108));
  Rng rng(0);
  const auto out = EvalPreprocess().apply(big, rng);
  ASSERT_EQ(out.rgb.size(1), 228);
  ASSERT_EQ(out.rgb.size(2), 304);
  EXPECT_EQ(out.gt_depth_mm[0][100][1].item<float>(), 0.0f);
  EXPECT_GT(out.gt_depth_mm[0][100][2].item<float>(), 0.0f);
  EXPECT_EQ(out.gt_depth_mm[0][100][302].item<float>(), 0.0f);
}

}  // namespace
}  // namespace endoddc::data
