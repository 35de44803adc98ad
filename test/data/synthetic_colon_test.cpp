#include "endoddc/data/synthetic_colon.h"

#include <cmath>
#include <cstring>

#include <gtest/gtest.h>

#include "endoddc/data/data_error.h"

namespace endoddc::data {
namespace {

ColonRenderOptions small_render(int64_t h = 48, int64_t w = 60) {
  ColonRenderOptions r;
  r.height = h;
  r.width = w;
  return r;
}

ColonSceneOptions short_scene() {
  ColonSceneOptions o;
  o.length_mm = 320.0;
  return o;
}

std::array<double, 3> back_project(const RenderedFrame& f, int64_t x, int64_t y) {
  const double z = f.depth_mm[static_cast<size_t>(y * f.width + x)];
  const double cam[3] = {z * (x - f.K.cx) / f.K.fx, z * (y - f.K.cy) / f.K.fy, z};
  const auto& R = f.pose.rotation;
  std::array<double, 3> w;
  for (int i = 0; i < 3; ++i) {
    w[i] = f.pose.position_mm[i] + R[3 * i] * cam[0] + R[3 * i + 1] * cam[1] + R[3 * i + 2] * cam[2];
  }
  return w;
}

double dot3(const std::array<double, 3>& a, const std::array<double, 3>& b) {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}
std::array<double, 3> sub3(const std::array<double, 3>& a, const std::array<double, 3>& b) {
  return {a[0] - b[0], a[1] - b[1], a[2] - b[2]};
}

TEST(SyntheticColon, SameSeedGivesTheSameBytes) {
  ColonRenderOptions r = small_render();
  r.sensor_noise = 0.01;
  const SyntheticColon a(short_scene(), 11), b(short_scene(), 11), c(short_scene(), 12);
  CameraPathOptions path;
  const auto fa = a.render(a.path_pose(path, 3), r, 99);
  const auto fb = b.render(b.path_pose(path, 3), r, 99);
  const auto fc = c.render(c.path_pose(path, 3), r, 99);
  ASSERT_EQ(fa.rgb.size(), static_cast<size_t>(48 * 60 * 3));
  EXPECT_EQ(0, std::memcmp(fa.rgb.data(), fb.rgb.data(), fa.rgb.size()));
  EXPECT_EQ(0, std::memcmp(fa.depth_mm.data(), fb.depth_mm.data(), fa.depth_mm.size() * sizeof(float)));
  EXPECT_NE(0, std::memcmp(fa.rgb.data(), fc.rgb.data(), fa.rgb.size()));
  EXPECT_NE(0, std::memcmp(fa.depth_mm.data(), fc.depth_mm.data(), fa.depth_mm.size() * sizeof(float)));
  // The sensor noise has its own seed.
  const auto fd = a.render(a.path_pose(path, 3), r, 100);
  EXPECT_NE(0, std::memcmp(fa.rgb.data(), fd.rgb.data(), fa.rgb.size()));
  EXPECT_EQ(0, std::memcmp(fa.depth_mm.data(), fd.depth_mm.data(), fa.depth_mm.size() * sizeof(float)));
}

TEST(SyntheticColon, UsesC3vdIntrinsicsScaledToTheImage) {
  const SyntheticColon colon(short_scene(), 1);
  const auto f = colon.render(colon.path_pose({}, 0), small_render(32, 40));
  // C3VD 1350 x 1080 scaled to 40 x 32, pixel-area convention.
  EXPECT_DOUBLE_EQ(f.K.fx, 802.319 * 40.0 / 1350.0);
  EXPECT_DOUBLE_EQ(f.K.fy, 801.885 * 32.0 / 1080.0);
  EXPECT_DOUBLE_EQ(f.K.cx, (668.286 + 0.5) * 40.0 / 1350.0 - 0.5);
  EXPECT_DOUBLE_EQ(f.K.cy, (547.733 + 0.5) * 32.0 / 1080.0 - 0.5);
}

// Every valid depth pixel, back-projected with K and the pose, lies on the analytic tube wall
// r(s, theta): the depth is the exact z of the ray's intersection with the wall.
TEST(SyntheticColon, DepthBackProjectsOntoTheWall) {
  const SyntheticColon colon(short_scene(), 5);
  CameraPathOptions path;
  const auto f = colon.render(colon.path_pose(path, 10), small_render(64, 80));
  int checked = 0, valid = 0;
  double worst = 0.0;
  for (int64_t y = 0; y < f.height; y += 3) {
    for (int64_t x = 0; x < f.width; x += 3) {
      const float z = f.depth_mm[static_cast<size_t>(y * f.width + x)];
      if (z == 0.0f) continue;
      ++valid;
      EXPECT_GT(z, 0.5f);
      EXPECT_LE(z, 100.0f);
      const auto p = back_project(f, x, y);
      // The wall point lies in the normal plane of its centreline point: solve (p - c(s)).T = 0.
      double best_s = 0.0, best_d = 1e30;
      for (double s = 0.0; s <= colon.options().length_mm; s += 1.0) {
        const double d = dot3(sub3(p, colon.centreline(s).point), sub3(p, colon.centreline(s).point));
        if (d < best_d) {
          best_d = d;
          best_s = s;
        }
      }
      double lo = std::max(0.0, best_s - 2.0), hi = best_s + 2.0;
      for (int it = 0; it < 60; ++it) {
        const double mid = 0.5 * (lo + hi);
        const auto fr = colon.centreline(mid);
        (dot3(sub3(p, fr.point), fr.tangent) > 0.0 ? lo : hi) = mid;
      }
      const auto fr = colon.centreline(0.5 * (lo + hi));
      const auto v = sub3(p, fr.point);
      const double theta = std::atan2(dot3(v, fr.binormal), dot3(v, fr.normal));
      const double rho = std::sqrt(dot3(v, v));
      const double wall = colon.radius_mm(0.5 * (lo + hi), theta < 0 ? theta + 2 * M_PI : theta);
      worst = std::max(worst, std::abs(rho - wall));
      ++checked;
    }
  }
  EXPECT_GT(valid, 0.8 * (22 * 27));
  ASSERT_GT(checked, 300);
  // Chord error of the tessellation: 0.5 mm rings across a fold ridge of height h <= 5.5 mm and
  // half-width w = 2.2 mm sag by up to h * (2 / w^2) * 0.5^2 / 8 = 0.07 mm; 160 segments of a
  // 16 mm circle by 0.003 mm.
  EXPECT_LT(worst, 0.08) << "largest distance from the wall, mm";
  RecordProperty("worst_wall_distance_mm", std::to_string(worst));
}

TEST(SyntheticColon, ConsecutiveFramesAreCoherent) {
  const SyntheticColon colon(short_scene(), 2);
  CameraPathOptions path;
  path.step_mm = 1.0;
  const auto r = small_render();
  const auto f0 = colon.render(colon.path_pose(path, 20), r);
  const auto f1 = colon.render(colon.path_pose(path, 21), r);
  const auto f40 = colon.render(colon.path_pose(path, 60), r);
  auto mean_diff = [](const RenderedFrame& a, const RenderedFrame& b) {
    double sum = 0.0;
    for (size_t i = 0; i < a.rgb.size(); ++i) sum += std::abs(int(a.rgb[i]) - int(b.rgb[i]));
    return sum / a.rgb.size();
  };
  EXPECT_LT(mean_diff(f0, f1), 0.5 * mean_diff(f0, f40));
  const auto& p0 = f0.pose.position_mm;
  const auto& p1 = f1.pose.position_mm;
  const double step = std::sqrt(dot3(sub3(p1, p0), sub3(p1, p0)));
  EXPECT_GT(step, 0.5);
  EXPECT_LT(step, 2.0);
}

// The documented light model with texture, specular and gamma switched off: a pixel's value
// falls off with the inverse square of its distance times cos^4 vignetting.
TEST(SyntheticColon, LightFallsOffWithDistanceAndVignetting) {
  ColonSceneOptions scene = short_scene();
  scene.mottle_contrast = 0.0;
  scene.vessel_contrast = 0.0;
  scene.bump_slope = 0.0;
  ColonRenderOptions r = small_render(64, 80);
  r.specular = 0.0;
  r.ambient = 0.0;
  r.gamma = 1.0;
  r.exposure = 0.5;
  const SyntheticColon colon(scene, 3);
  const auto pose = colon.path_pose({}, 5);
  const auto plain = colon.render(pose, r);
  ColonRenderOptions no_vig = r;
  no_vig.vignetting_exponent = 0.0;
  const auto flat = colon.render(pose, no_vig);
  // Vignetting: the ratio of the two renders is (1 + xn^2 + yn^2)^-2 wherever nothing clips.
  int compared = 0;
  for (int64_t y = 0; y < r.height; y += 4) {
    for (int64_t x = 0; x < r.width; x += 4) {
      const size_t i = static_cast<size_t>(y * r.width + x) * 3;
      if (flat.rgb[i] < 60 || flat.rgb[i] > 250) continue;
      const double xn = (x - plain.K.cx) / plain.K.fx, yn = (y - plain.K.cy) / plain.K.fy;
      const double expected = std::pow(1.0 + xn * xn + yn * yn, -2.0) * flat.rgb[i];
      EXPECT_NEAR(plain.rgb[i], expected, 1.0) << x << "," << y;
      ++compared;
    }
  }
  EXPECT_GT(compared, 20);
  // Inverse square: mean red of near pixels exceeds that of far ones by a large factor.
  double near_sum = 0, far_sum = 0;
  int near_n = 0, far_n = 0;
  for (size_t p = 0; p < flat.depth_mm.size(); ++p) {
    const float z = flat.depth_mm[p];
    if (z > 0 && z < 15) near_sum += flat.rgb[p * 3], ++near_n;
    if (z > 45 && z < 90) far_sum += flat.rgb[p * 3], ++far_n;
  }
  ASSERT_GT(near_n, 10);
  ASSERT_GT(far_n, 10);
  EXPECT_GT(near_sum / near_n, 4.0 * far_sum / far_n);
}

TEST(SyntheticColon, SpecularHighlightsAreWhiteAndSharp) {
  const SyntheticColon colon(short_scene(), 8);
  // On the centreline, looking straight at the wall: its centre faces the camera and the light.
  const auto f = colon.centreline(100.0);
  CameraPose pose;
  const auto& x = f.tangent;
  const auto& z = f.normal;
  const std::array<double, 3> y{z[1] * x[2] - z[2] * x[1], z[2] * x[0] - z[0] * x[2], z[0] * x[1] - z[1] * x[0]};
  pose.rotation = {x[0], y[0], z[0], x[1], y[1], z[1], x[2], y[2], z[2]};
  pose.position_mm = f.point;
  ColonRenderOptions r = small_render(128, 160);
  r.specular = 1.0;
  const auto shiny = colon.render(pose, r);
  r.specular = 0.0;
  const auto matte = colon.render(pose, r);
  int white = 0, brighter = 0;
  const size_t n = shiny.depth_mm.size();
  for (size_t p = 0; p < n; ++p) {
    if (shiny.rgb[3 * p + 1] >= 240 && shiny.rgb[3 * p + 2] >= 240) ++white;
    if (shiny.rgb[3 * p + 2] > matte.rgb[3 * p + 2] + 20) ++brighter;
    EXPECT_LT(matte.rgb[3 * p + 2], 240);  // the mucosa itself is never white
  }
  EXPECT_GT(white, 0);
  // Highlights are small: a few percent of the image at most.
  EXPECT_LT(brighter, static_cast<int>(0.05 * n)) << white;
  EXPECT_GT(brighter, white);
}

TEST(SyntheticColon, RejectsInvalidOptions) {
  ColonSceneOptions bad = short_scene();
  bad.radius_mm = -1.0;
  EXPECT_THROW(SyntheticColon(bad, 0), DataError);
  bad = short_scene();
  bad.curvature_per_mm = 0.2;
  EXPECT_THROW(SyntheticColon(bad, 0), DataError);
  const SyntheticColon colon(short_scene(), 0);
  ColonRenderOptions r = small_render();
  r.width = 0;
  EXPECT_THROW(colon.render(colon.path_pose({}, 0), r), DataError);
}

}  // namespace
}  // namespace endoddc::data
