#include "endoddc/synthetic/synthetic_colon.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <vector>

#include <gtest/gtest.h>

#include "endoddc/data/data_error.h"

namespace endoddc::synthetic {
// The data floor's types and helpers this file uses.
using data::DataError;
using data::Intrinsics;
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

struct WallCheck {
  int valid = 0;       // valid depth pixels on the grid
  int checked = 0;     // of those, back-projected and compared
  double worst = 0.0;  // largest |distance from the centreline - r(s, theta)|, mm
};

// Back-projects every valid depth pixel of a 3-pixel grid with K and the pose and compares its
// distance from the centreline with the analytic wall radius r(s, theta) there.
WallCheck check_wall(const SyntheticColon& colon, const RenderedFrame& f) {
  WallCheck c;
  for (int64_t y = 0; y < f.height; y += 3) {
    for (int64_t x = 0; x < f.width; x += 3) {
      const float z = f.depth_mm[static_cast<size_t>(y * f.width + x)];
      if (z == 0.0f) continue;
      ++c.valid;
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
      c.worst = std::max(c.worst, std::abs(rho - wall));
      ++c.checked;
    }
  }
  return c;
}

// Every valid depth pixel, back-projected with K and the pose, lies on the analytic tube wall
// r(s, theta): the depth is the exact z of the ray's intersection with the wall.
TEST(SyntheticColon, DepthBackProjectsOntoTheWall) {
  const SyntheticColon colon(short_scene(), 5);
  CameraPathOptions path;
  const auto f = colon.render(colon.path_pose(path, 10), small_render(64, 80));
  const WallCheck c = check_wall(colon, f);
  EXPECT_GT(c.valid, 0.8 * (22 * 27));
  ASSERT_GT(c.checked, 300);
  // Chord error of the tessellation: 0.5 mm rings across a fold ridge of height h <= 5.5 mm and
  // half-width w = 2.2 mm sag by up to h * (2 / w^2) * 0.5^2 / 8 = 0.07 mm; 160 segments of a
  // 16 mm circle by 0.003 mm.
  EXPECT_LT(c.worst, 0.08) << "largest distance from the wall, mm";
  RecordProperty("worst_wall_distance_mm", std::to_string(c.worst));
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

// ---------------------------------------------------------------------------------------------
// Light guides, automatic exposure, blur, textures and wall shapes.

// 64-bit FNV-1a of a frame's RGB and depth bytes.
uint64_t frame_hash(uint64_t h, const RenderedFrame& f) {
  auto add = [&h](const void* data, size_t n) {
    const auto* b = static_cast<const unsigned char*>(data);
    for (size_t i = 0; i < n; ++i) h = (h ^ b[i]) * 0x100000001B3ull;
  };
  add(f.rgb.data(), f.rgb.size());
  add(f.depth_mm.data(), f.depth_mm.size() * sizeof(float));
  return h;
}
constexpr uint64_t kFnvOffset = 0xCBF29CE484222325ull;

// The camera on the centreline at s, looking straight at the wall (x along the tube).
CameraPose facing_the_wall(const SyntheticColon& colon, double s) {
  const auto f = colon.centreline(s);
  CameraPose pose;
  const auto& x = f.tangent;
  const auto& z = f.normal;
  const std::array<double, 3> y{z[1] * x[2] - z[2] * x[1], z[2] * x[0] - z[0] * x[2], z[0] * x[1] - z[1] * x[0]};
  pose.rotation = {x[0], y[0], z[0], x[1], y[1], z[1], x[2], y[2], z[2]};
  pose.position_mm = f.point;
  return pose;
}

// A wall of constant albedo without relief, lit without specular or ambient light, gamma 1:
// 8-bit codes are proportional to the irradiance.
ColonSceneOptions plain_scene() {
  ColonSceneOptions scene = short_scene();
  scene.mottle_contrast = 0.0;
  scene.vessel_contrast = 0.0;
  scene.bump_slope = 0.0;
  return scene;
}
ColonRenderOptions linear_render(int64_t h, int64_t w) {
  ColonRenderOptions r = small_render(h, w);
  r.specular = 0.0;
  r.ambient = 0.0;
  r.gamma = 1.0;
  return r;
}

double mean_code(const RenderedFrame& f) {
  double sum = 0.0;
  for (uint8_t v : f.rgb) sum += v;
  return sum / static_cast<double>(f.rgb.size());
}

// Linear luminance of each pixel of a frame rendered with gamma 1.
std::vector<double> linear_luma(const RenderedFrame& f) {
  std::vector<double> y(f.depth_mm.size());
  for (size_t p = 0; p < y.size(); ++p) {
    y[p] = (0.2126 * f.rgb[3 * p] + 0.7152 * f.rgb[3 * p + 1] + 0.0722 * f.rgb[3 * p + 2]) / 255.0;
  }
  return y;
}

// Mean squared difference of horizontally and vertically adjacent green values.
double high_frequency_energy(const RenderedFrame& f) {
  double sum = 0.0;
  int64_t n = 0;
  auto g = [&](int64_t x, int64_t y) { return static_cast<double>(f.rgb[static_cast<size_t>((y * f.width + x) * 3 + 1)]); };
  for (int64_t y = 0; y + 1 < f.height; ++y) {
    for (int64_t x = 0; x + 1 < f.width; ++x) {
      const double dx = g(x + 1, y) - g(x, y), dy = g(x, y + 1) - g(x, y);
      sum += dx * dx + dy * dy;
      n += 2;
    }
  }
  return sum / static_cast<double>(n);
}

// Mean image x of the pixels selected by `take(pixel index)`.
template <typename Take>
double centroid_x(const RenderedFrame& f, Take take) {
  double sum = 0.0;
  int n = 0;
  for (int64_t y = 0; y < f.height; ++y) {
    for (int64_t x = 0; x < f.width; ++x) {
      if (take(static_cast<size_t>(y * f.width + x))) {
        sum += static_cast<double>(x);
        ++n;
      }
    }
  }
  return n > 0 ? sum / n : -1.0;
}

// Golden bytes of default frames (FNV-1a of RGB and depth, with and without sensor noise): the
// default options take the plain path (one isotropic light at the lens, round tube, mottled
// texture, no blur, no auto exposure), and its frames must not change silently, or datasets
// written earlier stop being reproducible. The value pins the double results of this platform's
// libm (pow, exp, sin); another libm may need it re-recorded.
TEST(SyntheticColon, DefaultsReproduceThePreviousRenderer) {
  const SyntheticColon colon(short_scene(), 21);
  ColonRenderOptions r = small_render(64, 80);
  uint64_t h = frame_hash(kFnvOffset, colon.render(colon.path_pose({}, 7), r));
  r.sensor_noise = 0.02;
  h = frame_hash(h, colon.render(colon.path_pose({}, 7), r, 5));
  EXPECT_EQ(h, 0xb9981efae65883fbull);
}

// The general light path (any position, direction and cone) agrees with the co-located one
// where they describe the same light, and strengths and exposure multiply.
TEST(SyntheticColon, LightGuidesReduceToTheCoLocatedLight) {
  const SyntheticColon colon(short_scene(), 6);
  const auto pose = colon.path_pose({}, 12);
  const ColonRenderOptions r = small_render(64, 80);
  const auto reference = colon.render(pose, r);
  auto max_diff = [&](const RenderedFrame& f) {
    int worst = 0;
    for (size_t i = 0; i < f.rgb.size(); ++i) worst = std::max(worst, std::abs(int(f.rgb[i]) - int(reference.rgb[i])));
    return worst;
  };
  // Half the strength at twice the exposure: the same bytes.
  ColonRenderOptions half = r;
  half.exposure = 2.0 * r.exposure;
  half.lights[0].strength = 0.5;
  EXPECT_EQ(colon.render(pose, half).rgb, reference.rgb);
  // A light a nanometre off the lens takes the general path (half vector, own distance).
  ColonRenderOptions nudged = r;
  nudged.lights[0].position_mm = {1e-6, 0.0, 0.0};
  EXPECT_LE(max_diff(colon.render(pose, nudged)), 1);
  // Two guides of half strength at the lens sum to one.
  ColonRenderOptions pair = nudged;
  pair.lights = {nudged.lights[0], nudged.lights[0]};
  pair.lights[0].strength = pair.lights[1].strength = 0.5;
  EXPECT_LE(max_diff(colon.render(pose, pair)), 1);
  // Depth never depends on the light.
  EXPECT_EQ(colon.render(pose, pair).depth_mm, reference.depth_mm);
}

// A light guide 5 mm to the camera's right moves the specular highlight (where the normal
// bisects the light and view directions, ~2.5 mm to the right on a wall facing the camera) and
// the brightest diffuse region (under the light) to the right.
TEST(SyntheticColon, OffAxisLightMovesTheHighlightAndTheBrightestRegion) {
  const SyntheticColon colon(short_scene(), 8);
  const auto pose = facing_the_wall(colon, 100.0);
  ColonRenderOptions r = small_render(128, 160);
  ColonRenderOptions offset = r;
  offset.lights[0].position_mm = {5.0, 0.0, 0.0};
  auto highlight_x = [&](const ColonRenderOptions& base) {
    ColonRenderOptions shiny = base, matte = base;
    shiny.specular = 1.0;
    matte.specular = 0.0;
    const auto a = colon.render(pose, shiny), b = colon.render(pose, matte);
    return centroid_x(a, [&](size_t p) { return a.rgb[3 * p + 2] > b.rgb[3 * p + 2] + 20; });
  };
  const double co_located = highlight_x(r), shifted = highlight_x(offset);
  ASSERT_GE(co_located, 0.0);
  ASSERT_GE(shifted, 0.0);
  EXPECT_GT(shifted - co_located, 5.0) << co_located << " -> " << shifted;

  // Brightest 5 % of the red channel without specular.
  auto bright_x = [&](const ColonRenderOptions& base) {
    ColonRenderOptions matte = base;
    matte.specular = 0.0;
    matte.vignetting_exponent = 0.0;
    const auto f = colon.render(pose, matte);
    std::vector<uint8_t> red(f.depth_mm.size());
    for (size_t p = 0; p < red.size(); ++p) red[p] = f.rgb[3 * p];
    auto sorted = red;
    std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(0.95 * sorted.size()), sorted.end());
    const uint8_t threshold = sorted[static_cast<size_t>(0.95 * sorted.size())];
    return centroid_x(f, [&](size_t p) { return red[p] >= threshold; });
  };
  const double bright_shift = bright_x(offset) - bright_x(r);
  EXPECT_GT(bright_shift, 3.0);
  RecordProperty("shifts_px", std::to_string(shifted - co_located) + " " + std::to_string(bright_shift));
}

// Inverse square from the light's own position: a guide 5 mm behind the lens lights the wall
// point on the optical axis, at depth d, by (d / (d + 5))^2 of a guide at the lens (same
// direction, so the same n.l).
TEST(SyntheticColon, OffsetLightFallsOffFromItsOwnPosition) {
  const SyntheticColon colon(plain_scene(), 8);
  const auto pose = facing_the_wall(colon, 100.0);
  ColonRenderOptions r = linear_render(65, 81);
  r.vignetting_exponent = 0.0;
  r.intrinsics = Intrinsics{60.0, 60.0, 40.0, 32.0};
  r.exposure = 0.5;
  ColonRenderOptions back = r;
  back.lights[0].position_mm = {0.0, 0.0, -5.0};
  const auto a = colon.render(pose, r), b = colon.render(pose, back);
  const size_t centre = 32 * 81 + 40;
  const double d = a.depth_mm[centre];
  ASSERT_GT(d, 5.0);
  ASSERT_GT(a.rgb[3 * centre], 100);
  ASSERT_LT(a.rgb[3 * centre], 255);
  const double expected = a.rgb[3 * centre] * (d / (d + 5.0)) * (d / (d + 5.0));
  EXPECT_NEAR(b.rgb[3 * centre], expected, 1.0) << "depth " << d;
}

// A guide's cos^k cone: for a guide at the lens the emitted ray to pixel (xn, yn) leaves at
// cos = 1 / sqrt(1 + xn^2 + yn^2) from the axis, so k = 2 scales it by 1 / (1 + xn^2 + yn^2).
TEST(SyntheticColon, LightConeFallsOffAsCosToTheK) {
  const SyntheticColon colon(plain_scene(), 3);
  const auto pose = colon.path_pose({}, 5);
  ColonRenderOptions r = linear_render(64, 80);
  r.exposure = 0.5;
  r.vignetting_exponent = 0.0;
  ColonRenderOptions cone = r;
  cone.lights[0].falloff_exponent = 2.0;
  const auto flat = colon.render(pose, r), coned = colon.render(pose, cone);
  int compared = 0;
  for (int64_t y = 0; y < r.height; y += 4) {
    for (int64_t x = 0; x < r.width; x += 4) {
      const size_t i = static_cast<size_t>(y * r.width + x) * 3;
      if (flat.rgb[i] < 60 || flat.rgb[i] > 250) continue;
      const double xn = (x - flat.K.cx) / flat.K.fx, yn = (y - flat.K.cy) / flat.K.fy;
      EXPECT_NEAR(coned.rgb[i], flat.rgb[i] / (1.0 + xn * xn + yn * yn), 1.0) << x << "," << y;
      ++compared;
    }
  }
  EXPECT_GT(compared, 20);
  // Tilting the cone's axis 20 degrees to the right brightens the right half against the left.
  auto right_over_left = [&](const RenderedFrame& f) {
    double left = 0.0, right = 0.0;
    for (int64_t y = 0; y < f.height; ++y) {
      for (int64_t x = 0; x < f.width; ++x) (x < f.width / 2 ? left : right) += f.rgb[static_cast<size_t>(y * f.width + x) * 3];
    }
    return right / left;
  };
  ColonRenderOptions tilted = cone;
  tilted.lights[0].falloff_exponent = 8.0;
  tilted.lights[0].direction = {std::sin(20.0 * M_PI / 180.0), 0.0, std::cos(20.0 * M_PI / 180.0)};
  const double tilted_ratio = right_over_left(colon.render(pose, tilted)), flat_ratio = right_over_left(flat);
  EXPECT_GT(tilted_ratio, 1.3 * flat_ratio);
  RecordProperty("right_over_left", std::to_string(flat_ratio) + " -> " + std::to_string(tilted_ratio));
}

// With automatic exposure two exposures of the same view look alike; without it they do not.
TEST(SyntheticColon, AutoExposureRemovesTheExposureScale) {
  const SyntheticColon colon(short_scene(), 4);
  const auto pose = colon.path_pose({}, 30);
  auto gap = [&](AutoExposureMode mode, double ambient) {
    ColonRenderOptions dim = small_render(96, 120);
    dim.ambient = ambient;
    dim.auto_exposure.mode = mode;
    dim.auto_exposure.target = mode == AutoExposureMode::kPercentile ? 0.25 : 0.08;
    ColonRenderOptions bright = dim;
    dim.exposure = 0.3;
    bright.exposure = 1.2;
    return mean_code(colon.render(pose, bright)) - mean_code(colon.render(pose, dim));
  };
  const double off = gap(AutoExposureMode::kNone, 0.01);
  EXPECT_GT(off, 25.0);
  // Without ambient light the frame's radiance scales with the exposure, which the gain undoes.
  EXPECT_LT(std::abs(gap(AutoExposureMode::kMean, 0.0)), 0.05);
  EXPECT_LT(std::abs(gap(AutoExposureMode::kPercentile, 0.0)), 0.05);
  // The ambient term does not scale with the exposure, so it leaves a small difference.
  EXPECT_LT(std::abs(gap(AutoExposureMode::kMean, 0.01)), 0.15 * off);
  EXPECT_LT(std::abs(gap(AutoExposureMode::kPercentile, 0.01)), 0.15 * off);
}

// The metered statistic lands on the target, and a gain clamped to 1 is no auto exposure.
TEST(SyntheticColon, AutoExposureBringsTheStatisticToTheTarget) {
  const SyntheticColon colon(short_scene(), 4);
  const auto pose = colon.path_pose({}, 30);
  ColonRenderOptions r = small_render(96, 120);
  r.gamma = 1.0;
  r.auto_exposure.mode = AutoExposureMode::kMean;
  r.auto_exposure.target = 0.1;
  auto y = linear_luma(colon.render(pose, r));
  double mean = 0.0;
  for (double v : y) mean += v;
  EXPECT_NEAR(mean / y.size(), 0.1, 0.003);

  r.auto_exposure.mode = AutoExposureMode::kPercentile;
  r.auto_exposure.percentile = 0.9;
  r.auto_exposure.target = 0.3;
  y = linear_luma(colon.render(pose, r));
  std::nth_element(y.begin(), y.begin() + static_cast<std::ptrdiff_t>(0.9 * (y.size() - 1)), y.end());
  EXPECT_NEAR(y[static_cast<size_t>(0.9 * (y.size() - 1))], 0.3, 0.01);

  ColonRenderOptions fixed = small_render(96, 120), unity = fixed;
  unity.auto_exposure.mode = AutoExposureMode::kMean;
  unity.auto_exposure.min_gain = unity.auto_exposure.max_gain = 1.0;
  EXPECT_EQ(colon.render(pose, unity).rgb, colon.render(pose, fixed).rgb);
}

// Optical blur removes high spatial frequencies from the RGB and leaves the depth bit-identical.
TEST(SyntheticColon, BlurLowersHighFrequenciesAndKeepsDepthExact) {
  const SyntheticColon colon(short_scene(), 9);
  const auto pose = colon.path_pose({}, 20);
  ColonRenderOptions r = small_render(96, 120);
  const auto sharp = colon.render(pose, r);
  r.blur_sigma_px = 0.7;
  const auto soft = colon.render(pose, r);
  r.blur_sigma_px = 1.5;
  const auto blurred = colon.render(pose, r);
  EXPECT_LT(high_frequency_energy(soft), 0.8 * high_frequency_energy(sharp));
  EXPECT_LT(high_frequency_energy(blurred), 0.3 * high_frequency_energy(sharp));
  EXPECT_NEAR(mean_code(blurred), mean_code(sharp), 1.0);
  RecordProperty("energies", std::to_string(high_frequency_energy(sharp)) + " " +
                                 std::to_string(high_frequency_energy(soft)) + " " +
                                 std::to_string(high_frequency_energy(blurred)));
  EXPECT_EQ(0, std::memcmp(blurred.depth_mm.data(), sharp.depth_mm.data(), sharp.depth_mm.size() * sizeof(float)));
}

struct AlbedoStats {
  double spread = 0.0;    // standard deviation / mean of the green albedo
  double vessels = 0.0;   // fraction darker than 0.8 x the median green albedo
  double fine = 0.0;      // mean |A(s + 0.25 mm) - A(s)| of green / mean green
  double min = 1.0, max = 0.0;  // over all channels
};

AlbedoStats albedo_stats(TissueTexture texture) {
  ColonSceneOptions o = short_scene();
  o.texture = texture;
  const SyntheticColon colon(o, 3);
  std::vector<double> green;
  double fine = 0.0;
  AlbedoStats st;
  for (double s = 20.0; s < 180.0; s += 0.37) {
    for (double theta = 0.0; theta < 2.0 * M_PI; theta += 0.021) {
      const auto a = colon.albedo_rgb(s, theta);
      green.push_back(a[1]);
      fine += std::abs(colon.albedo_rgb(s + 0.25, theta)[1] - a[1]);
      for (double v : a) st.min = std::min(st.min, v), st.max = std::max(st.max, v);
    }
  }
  double mean = 0.0;
  for (double v : green) mean += v;
  mean /= green.size();
  double var = 0.0;
  for (double v : green) var += (v - mean) * (v - mean);
  auto sorted = green;
  std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(sorted.size() / 2), sorted.end());
  const double median = sorted[sorted.size() / 2];
  for (double v : green) st.vessels += v < 0.8 * median;
  st.vessels /= green.size();
  st.spread = std::sqrt(var / green.size()) / mean;
  st.fine = fine / green.size() / mean;
  return st;
}

// Each texture changes the albedo statistics as TissueTexture documents.
TEST(SyntheticColon, TextureTypesChangeTheAlbedoAsDocumented) {
  const auto mottled = albedo_stats(TissueTexture::kMottled);
  const auto vascular = albedo_stats(TissueTexture::kVascular);
  const auto smooth = albedo_stats(TissueTexture::kSmooth);
  const auto granular = albedo_stats(TissueTexture::kGranular);
  EXPECT_GT(mottled.vessels, 0.02);
  EXPECT_GE(vascular.vessels, 2.0 * mottled.vessels);
  EXPECT_LE(smooth.spread, 0.25 * mottled.spread);
  EXPECT_EQ(smooth.vessels, 0.0);
  EXPECT_GE(granular.fine, 2.0 * mottled.fine);
  for (const auto& st : {mottled, vascular, smooth, granular}) {
    EXPECT_GE(st.min, 0.0);
    EXPECT_LE(st.max, 1.0);
  }
  // In the image too: the same view has less fine texture on a smooth wall, more on a granular.
  auto energy = [](TissueTexture texture) {
    ColonSceneOptions o = short_scene();
    o.texture = texture;
    o.bump_slope = 0.0;
    const SyntheticColon colon(o, 3);
    ColonRenderOptions r = small_render(96, 120);
    r.specular = 0.0;
    return high_frequency_energy(colon.render(colon.path_pose({}, 25), r));
  };
  const double e_mottled = energy(TissueTexture::kMottled), e_vascular = energy(TissueTexture::kVascular);
  const double e_smooth = energy(TissueTexture::kSmooth), e_granular = energy(TissueTexture::kGranular);
  EXPECT_LT(e_smooth, e_mottled);
  EXPECT_GT(e_vascular, e_mottled);
  EXPECT_GT(e_granular, 1.5 * e_mottled);
  RecordProperty("image_energies", std::to_string(e_mottled) + " " + std::to_string(e_vascular) + " " +
                                       std::to_string(e_smooth) + " " + std::to_string(e_granular));
  RecordProperty("albedo_stats", std::to_string(mottled.vessels) + " " + std::to_string(vascular.vessels) + " " +
                                     std::to_string(mottled.spread) + " " + std::to_string(smooth.spread) + " " +
                                     std::to_string(mottled.fine) + " " + std::to_string(granular.fine));
  // The default albedo is the pink family.
  EXPECT_EQ(tissue_albedo_rgb(TissueColour::kPink), ColonSceneOptions{}.albedo_rgb);
  // Vessels darken each channel by its absorption: none absorbed is no vessels.
  ColonSceneOptions clear = short_scene(), no_vessels = short_scene();
  clear.vessel_absorption_rgb = {0.0, 0.0, 0.0};
  no_vessels.vessel_contrast = 0.0;
  const SyntheticColon a(clear, 3), b(no_vessels, 3), c(short_scene(), 3);
  int darker = 0;
  for (double s = 20.0; s < 60.0; s += 0.5) {
    for (double theta = 0.0; theta < 2.0 * M_PI; theta += 0.05) {
      EXPECT_EQ(a.albedo_rgb(s, theta), b.albedo_rgb(s, theta));
      darker += c.albedo_rgb(s, theta)[1] < b.albedo_rgb(s, theta)[1] - 0.01;
    }
  }
  EXPECT_GT(darker, 50);
}

// Radii of the same seed's round and shaped tubes on a grid (s in [30, 290), theta round).
struct RadiusPair {
  double s, theta, round, shaped;
};
std::vector<RadiusPair> radius_pairs(const ColonSceneOptions& round, const ColonSceneOptions& shaped, uint64_t seed) {
  const SyntheticColon a(round, seed), b(shaped, seed);
  std::vector<RadiusPair> out;
  for (double s = 30.0; s < 290.0; s += 2.0) {
    for (int k = 0; k < 180; ++k) {
      const double theta = 2.0 * M_PI * k / 180.0;
      out.push_back({s, theta, a.radius_mm(s, theta), b.radius_mm(s, theta)});
    }
  }
  return out;
}

// A flattened cross-section scales the radius by 1 + f cos(2 (theta - phi)): up by f on one
// axis, down by f on the axis a quarter turn away.
TEST(SyntheticColon, FlatteningMakesTheCrossSectionElliptic) {
  ColonSceneOptions round = short_scene();
  round.wall_noise_mm = 0.0;  // the ratio is then exactly shape(s, theta)
  ColonSceneOptions flat = round;
  flat.flattening = 0.3;
  const auto pairs = radius_pairs(round, flat, 12);
  for (size_t i = 0; i < pairs.size(); i += 180) {
    double hi = 0.0, lo = 10.0, theta_hi = 0.0, theta_lo = 0.0;
    for (size_t k = i; k < i + 180; ++k) {
      const double ratio = pairs[k].shaped / pairs[k].round;
      if (ratio > hi) hi = ratio, theta_hi = pairs[k].theta;
      if (ratio < lo) lo = ratio, theta_lo = pairs[k].theta;
    }
    EXPECT_NEAR(hi, 1.3, 0.002) << pairs[i].s;
    EXPECT_NEAR(lo, 0.7, 0.002) << pairs[i].s;
    EXPECT_NEAR(std::abs(std::remainder(theta_hi - theta_lo, M_PI)), 0.5 * M_PI, 0.04) << pairs[i].s;
  }
}

// A partly collapsed cross-section sags on one side only: the radius drops on less than half the
// circumference and is unchanged (exactly) on the rest; the sag reaches a good part of the
// radius somewhere along the tube.
TEST(SyntheticColon, CollapseSagsOneSideOfTheWall) {
  ColonSceneOptions round = short_scene();
  ColonSceneOptions collapsed = round;
  collapsed.collapse = 0.5;
  const auto pairs = radius_pairs(round, collapsed, 13);
  double deepest = 0.0;
  for (size_t i = 0; i < pairs.size(); i += 180) {
    int sagging = 0;
    for (size_t k = i; k < i + 180; ++k) {
      const double drop = pairs[k].round - pairs[k].shaped;
      EXPECT_GE(drop, -1e-12);
      if (drop > 1e-12) ++sagging;
      deepest = std::max(deepest, drop / pairs[k].round);
    }
    EXPECT_LE(sagging, 90) << pairs[i].s;
  }
  EXPECT_GT(deepest, 0.3);
  EXPECT_LT(deepest, 0.5 + 1e-9);
}

// Bulges only ever raise the wall into the lumen, locally, by up to about their height.
TEST(SyntheticColon, BulgesRaiseTheWallLocally) {
  ColonSceneOptions round = short_scene();
  ColonSceneOptions bumpy = round;
  bumpy.bulges_per_100mm = 5.0;
  bumpy.bulge_height_mm = 3.0;
  const auto pairs = radius_pairs(round, bumpy, 14);
  double highest = 0.0;
  int raised = 0;
  for (const auto& p : pairs) {
    const double rise = p.round - p.shaped;
    EXPECT_GE(rise, 0.0);
    highest = std::max(highest, rise);
    raised += rise > 0.1;
  }
  EXPECT_GT(highest, 1.5);
  EXPECT_LT(highest, 2.0 * 3.0);
  EXPECT_GT(raised, 0);
  EXPECT_LT(raised, 0.2 * pairs.size());
}

// Depth stays exact on every wall shape: valid pixels back-project onto the analytic wall, and
// the camera path stays inside the lumen (most pixels see wall within range).
TEST(SyntheticColon, DepthBackProjectsOntoShapedWalls) {
  ColonSceneOptions flat = short_scene(), collapsed = flat, bumpy = flat, all = flat;
  flat.flattening = 0.3;
  collapsed.collapse = 0.5;
  bumpy.bulges_per_100mm = 6.0;
  bumpy.bulge_height_mm = 3.0;
  all.flattening = 0.25;
  all.collapse = 0.4;
  all.bulges_per_100mm = 6.0;
  all.bulge_height_mm = 3.0;
  const std::pair<const char*, ColonSceneOptions> scenes[] = {
      {"flattened", flat}, {"collapsed", collapsed}, {"bulges", bumpy}, {"all", all}};
  double worst = 0.0;
  for (const auto& [name, scene] : scenes) {
    const SyntheticColon colon(scene, 5);
    for (int frame : {10, 60, 110}) {
      const auto f = colon.render(colon.path_pose({}, frame), small_render(64, 80));
      const WallCheck c = check_wall(colon, f);
      EXPECT_GT(c.valid, 0.8 * (22 * 27)) << name << " frame " << frame;
      EXPECT_LT(c.worst, 0.08) << name << " frame " << frame << ": largest distance from the wall, mm";
      worst = std::max(worst, c.worst);
    }
  }
  RecordProperty("worst_wall_distance_mm", std::to_string(worst));
}

TEST(SyntheticColon, RejectsInvalidLightExposureBlurTextureAndShape) {
  const SyntheticColon colon(short_scene(), 0);
  const auto pose = colon.path_pose({}, 0);
  auto rejects = [&](auto change) {
    ColonRenderOptions r = small_render();
    change(r);
    return [&colon, &pose, r] { colon.render(pose, r); };
  };
  EXPECT_THROW(rejects([](auto& r) { r.lights.clear(); })(), DataError);
  EXPECT_THROW(rejects([](auto& r) { r.lights.resize(kMaxLightGuides + 1); })(), DataError);
  EXPECT_THROW(rejects([](auto& r) { r.lights[0].position_mm = {30.0, 0.0, 0.0}; })(), DataError);
  EXPECT_THROW(rejects([](auto& r) { r.lights[0].direction = {0.0, 0.0, 0.0}; })(), DataError);
  EXPECT_THROW(rejects([](auto& r) { r.lights[0].strength = -1.0; })(), DataError);
  EXPECT_THROW(rejects([](auto& r) { r.lights[0].strength = 0.0; })(), DataError);
  EXPECT_THROW(rejects([](auto& r) { r.lights[0].falloff_exponent = -1.0; })(), DataError);
  EXPECT_THROW(rejects([](auto& r) { r.blur_sigma_px = -0.5; })(), DataError);
  EXPECT_THROW(rejects([](auto& r) { r.auto_exposure.percentile = 1.0; })(), DataError);
  EXPECT_THROW(rejects([](auto& r) { r.auto_exposure.target = 0.0; })(), DataError);
  EXPECT_THROW(rejects([](auto& r) { r.auto_exposure.min_gain = 3.0, r.auto_exposure.max_gain = 2.0; })(), DataError);
  auto bad_scene = [](auto change) {
    ColonSceneOptions o = short_scene();
    change(o);
    return o;
  };
  EXPECT_THROW(SyntheticColon(bad_scene([](auto& o) { o.flattening = 0.5; }), 0), DataError);
  EXPECT_THROW(SyntheticColon(bad_scene([](auto& o) { o.collapse = 0.7; }), 0), DataError);
  EXPECT_THROW(SyntheticColon(bad_scene([](auto& o) { o.bulge_height_mm = 7.0; }), 0), DataError);
  EXPECT_THROW(SyntheticColon(bad_scene([](auto& o) { o.bulges_per_100mm = -1.0; }), 0), DataError);
  EXPECT_THROW(SyntheticColon(bad_scene([](auto& o) { o.granule_contrast = 1.0; }), 0), DataError);
  EXPECT_THROW(SyntheticColon(bad_scene([](auto& o) { o.vessel_absorption_rgb[1] = 1.5; }), 0), DataError);
  EXPECT_THROW(SyntheticColon(bad_scene([](auto& o) { o.texture = static_cast<TissueTexture>(9); }), 0), DataError);
}

}  // namespace
}  // namespace endoddc::synthetic
