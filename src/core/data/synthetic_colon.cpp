#include "endoddc/data/synthetic_colon.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "endoddc/data/data_error.h"
#include "endoddc/data/random.h"
#include "noise_field.h"
#include "vec3.h"

namespace endoddc::data {
namespace {

constexpr double kTwoPi = 2.0 * M_PI;
// Streams of the scene seed, so that adding a feature never changes the others' numbers.
constexpr uint64_t kCentrelineStream = 1;
constexpr uint64_t kRadiusStream = 2;
constexpr uint64_t kFoldStream = 3;
constexpr uint64_t kWallNoiseStream = 4;
constexpr uint64_t kTextureStream = 5;
constexpr uint64_t kPathStream = 6;
// A fold's ridge is negligible (exp(-16)) beyond this many half-widths.
constexpr double kFoldReach = 4.0;
// Folds never close the lumen: their summed relative height is capped.
constexpr double kMaxFoldFraction = 0.85;
// The swept circle stays free of self-intersection while curvature * radius is below this.
constexpr double kMaxCurvatureRadius = 0.8;
// Bins of the linear-to-8-bit table.
constexpr int kCodeBins = 4096;
// Specular terms below this are skipped (saves a pow per pixel).
constexpr double kSpecularCutoff = 1e-4;

void require(bool ok, const char* where, const std::string& what) {
  if (!ok) throw DataError(where, what);
}

/// A smooth seeded function of arc length with |f| <= 1: a sum of sinusoids of random
/// wavelength around `wavelength` and random phase.
class SmoothCurve {
 public:
  SmoothCurve() = default;
  SmoothCurve(Rng& rng, double wavelength, int waves = 3) {
    double total = 0.0;
    for (int i = 0; i < waves; ++i) {
      Wave w;
      w.amplitude = rng.uniform(0.5, 1.0);
      w.k = kTwoPi / (wavelength * rng.uniform(0.6, 1.6));
      w.phase = rng.uniform(0.0, kTwoPi);
      total += w.amplitude;
      waves_.push_back(w);
    }
    for (auto& w : waves_) w.amplitude /= total;
  }
  double operator()(double s) const {
    double v = 0.0;
    for (const auto& w : waves_) v += w.amplitude * std::sin(w.k * s + w.phase);
    return v;
  }

 private:
  struct Wave {
    double amplitude, k, phase;
  };
  std::vector<Wave> waves_;
};

struct Fold {
  double s;           // arc length of the ridge
  double height;      // fraction of R(s)
  double lobe_phase;  // angle of a lobe maximum
  double tilt_mm;     // axial shift amplitude round the circumference
  double tilt_phase;
};

// One vertex of the per-frame mesh, in camera coordinates.
struct CamVertex {
  double x, y, z;     // mm
  double nx, ny, nz;  // smooth inward normal
  double s, theta;    // texture coordinates
  double u, v;        // projection (valid when z >= near)
};

CamVertex lerp(const CamVertex& a, const CamVertex& b, double t) {
  CamVertex r;
  r.x = a.x + t * (b.x - a.x);
  r.y = a.y + t * (b.y - a.y);
  r.z = a.z + t * (b.z - a.z);
  r.nx = a.nx + t * (b.nx - a.nx);
  r.ny = a.ny + t * (b.ny - a.ny);
  r.nz = a.nz + t * (b.nz - a.nz);
  r.s = a.s + t * (b.s - a.s);
  r.theta = a.theta + t * (b.theta - a.theta);
  r.u = r.v = 0.0;
  return r;
}

}  // namespace

void ColonSceneOptions::validate() const {
  const char* w = "ColonSceneOptions";
  require(radius_mm > 0.0, w, "radius_mm must be positive");
  require(mesh_step_mm > 0.0 && mesh_step_mm <= radius_mm, w,
          "mesh_step_mm must be in (0, radius_mm]");
  require(length_mm >= 10.0 * mesh_step_mm, w, "length_mm must be at least 10 mesh steps");
  require(mesh_segments >= 8 && mesh_segments <= 4096, w, "mesh_segments must be in [8, 4096]");
  require(curvature_per_mm >= 0.0 && bend_wavelength_mm > 0.0, w,
          "curvature_per_mm must be >= 0 and bend_wavelength_mm > 0");
  require(radius_variation >= 0.0 && radius_variation < 0.5 && radius_wavelength_mm > 0.0, w,
          "radius_variation must be in [0, 0.5) and radius_wavelength_mm > 0");
  require(fold_spacing_mm > 0.0 && fold_spacing_jitter >= 0.0 && fold_spacing_jitter < 1.0, w,
          "fold_spacing_mm must be positive and fold_spacing_jitter in [0, 1)");
  require(fold_height >= 0.0 && fold_height_jitter >= 0.0 && fold_height_jitter < 1.0, w,
          "fold_height must be >= 0 and fold_height_jitter in [0, 1)");
  require(fold_width_mm > 0.0 && fold_lobes >= 0 && fold_lobe_contrast >= 0.0 &&
              fold_lobe_contrast <= 1.0 && fold_tilt >= 0.0,
          w, "fold_width_mm > 0, fold_lobes >= 0, fold_lobe_contrast in [0, 1], fold_tilt >= 0");
  require(wall_noise_mm >= 0.0 && wall_noise_mm < 0.5 * radius_mm && wall_noise_scale_mm > 0.0, w,
          "wall_noise_mm must be in [0, radius/2) and wall_noise_scale_mm > 0");
  const double max_radius = radius_mm * (1.0 + radius_variation) + wall_noise_mm;
  require(std::sqrt(2.0) * curvature_per_mm * max_radius < kMaxCurvatureRadius, w,
          "curvature_per_mm too high for the radius: the wall would fold onto itself");
  for (double a : albedo_rgb) require(a >= 0.0 && a <= 1.0, w, "albedo_rgb must be in [0, 1]");
  require(mottle_contrast >= 0.0 && mottle_contrast < 1.0 && mottle_scale_mm > 0.0, w,
          "mottle_contrast must be in [0, 1) and mottle_scale_mm > 0");
  require(bump_slope >= 0.0 && bump_scale_mm > 0.0, w, "bump_slope must be >= 0 and bump_scale_mm > 0");
  require(vessel_contrast >= 0.0 && vessel_contrast <= 1.0 && vessel_scale_mm > 0.0 &&
              vessel_width > 0.0,
          w, "vessel_contrast must be in [0, 1], vessel_scale_mm and vessel_width > 0");
}

Intrinsics ColonRenderOptions::resolved_intrinsics() const {
  return intrinsics ? *intrinsics : c3vd_camera().at_size(width, height);
}

void ColonRenderOptions::validate() const {
  const char* w = "ColonRenderOptions";
  require(height > 0 && width > 0 && height <= 8192 && width <= 8192, w,
          "height and width must be in [1, 8192]");
  const auto k = resolved_intrinsics();
  require(k.fx > 0.0 && k.fy > 0.0 && std::isfinite(k.cx) && std::isfinite(k.cy), w,
          "intrinsics need positive focal lengths");
  require(max_depth_mm > 0.0 && near_mm > 0.0 && near_mm < max_depth_mm && view_range_mm > 0.0, w,
          "need 0 < near_mm < max_depth_mm and view_range_mm > 0");
  require(exposure > 0.0 && reference_distance_mm > 0.0 && specular >= 0.0 && shininess >= 1.0 &&
              ambient >= 0.0 && vignetting_exponent >= 0.0 && gamma > 0.0 && sensor_noise >= 0.0,
          w, "light and sensor parameters must be non-negative (shininess >= 1, gamma > 0)");
}

struct SyntheticColon::Impl {
  ColonSceneOptions o;
  uint64_t seed = 0;
  double ds = 0.0;
  int rings = 0;
  int cols = 0;  // mesh_segments + 1: the seam column is duplicated with theta = 2 pi
  std::vector<Vec3> c, t, n, b;
  SmoothCurve radius_curve;
  std::vector<Fold> folds;
  NoiseField wall_noise, wall_noise_fine;
  NoiseField mottle, vessel_warp, vessel, vessel_fine, bump;
  std::vector<float> vertex_pos;     // rings * cols * 3, world mm
  std::vector<float> vertex_normal;  // rings * cols * 3, inward unit normal
  std::vector<double> column_theta;  // cols

  double mean_radius(double s) const {
    return o.radius_mm * (1.0 + o.radius_variation * radius_curve(s));
  }

  double fold_fraction(double s, double theta) const {
    const double reach = kFoldReach * o.fold_width_mm + o.fold_tilt * o.radius_mm;
    auto it = std::lower_bound(folds.begin(), folds.end(), s - reach,
                               [](const Fold& f, double v) { return f.s < v; });
    double sum = 0.0;
    for (; it != folds.end() && it->s <= s + reach; ++it) {
      const double centre = it->s + it->tilt_mm * std::sin(theta - it->tilt_phase);
      const double d = (s - centre) / o.fold_width_mm;
      const double lobe =
          o.fold_lobes > 0
              ? 1.0 - o.fold_lobe_contrast *
                          (0.5 - 0.5 * std::cos(o.fold_lobes * (theta - it->lobe_phase)))
              : 1.0;
      sum += it->height * lobe * std::exp(-d * d);
    }
    return std::min(sum, kMaxFoldFraction);
  }

  double radius(double s, double theta) const {
    const double y = theta / kTwoPi;
    const double noise = 0.7 * wall_noise.eval(s / o.wall_noise_scale_mm, y) +
                         0.3 * wall_noise_fine.eval(2.0 * s / o.wall_noise_scale_mm, y);
    return mean_radius(s) * (1.0 - fold_fraction(s, theta)) + o.wall_noise_mm * noise;
  }

  Vec3 point(int ring, double theta) const {
    const double r = radius(ring * ds, theta);
    return c[ring] + (n[ring] * std::cos(theta) + b[ring] * std::sin(theta)) * r;
  }

  void build_centreline(Rng& rng) {
    rings = static_cast<int>(std::ceil(o.length_mm / ds)) + 1;
    SmoothCurve k1(rng, o.bend_wavelength_mm), k2(rng, o.bend_wavelength_mm);
    c.resize(rings);
    t.resize(rings);
    n.resize(rings);
    b.resize(rings);
    c[0] = {0, 0, 0};
    t[0] = {0, 0, 1};
    n[0] = {1, 0, 0};
    b[0] = {0, 1, 0};
    // Bishop (rotation-minimising) frame: T' = k1 N + k2 B, N' = -k1 T, B' = -k2 T.
    for (int i = 0; i + 1 < rings; ++i) {
      const double sm = (i + 0.5) * ds;
      const double a1 = o.curvature_per_mm * k1(sm);
      const double a2 = o.curvature_per_mm * k2(sm);
      Vec3 tn = normalized(t[i] + (n[i] * a1 + b[i] * a2) * ds);
      Vec3 nn = n[i] - t[i] * (a1 * ds);
      nn = normalized(nn - tn * dot(nn, tn));
      t[i + 1] = tn;
      n[i + 1] = nn;
      b[i + 1] = cross(tn, nn);
      c[i + 1] = c[i] + (t[i] + tn) * (0.5 * ds);
    }
  }

  void build_folds(Rng& rng) {
    double s = o.fold_spacing_mm * rng.uniform(0.2, 1.0);
    while (s < o.length_mm + o.fold_spacing_mm) {
      Fold f;
      f.s = s;
      f.height = o.fold_height * (1.0 + o.fold_height_jitter * rng.uniform(-1.0, 1.0));
      f.lobe_phase = rng.uniform(0.0, kTwoPi);
      f.tilt_mm = o.fold_tilt * o.radius_mm * rng.uniform(-1.0, 1.0);
      f.tilt_phase = rng.uniform(0.0, kTwoPi);
      folds.push_back(f);
      s += o.fold_spacing_mm * (1.0 + o.fold_spacing_jitter * rng.uniform(-1.0, 1.0));
    }
  }

  void build_textures() {
    const double circumference = kTwoPi * o.radius_mm;
    auto field = [&](double scale_mm, uint64_t stream) {
      const int x_cells = static_cast<int>(std::ceil(o.length_mm / scale_mm)) + 2;
      const int period = std::max(3, static_cast<int>(std::lround(circumference / scale_mm)));
      return NoiseField(x_cells, period, mix_seed(seed, stream));
    };
    wall_noise = field(o.wall_noise_scale_mm, kWallNoiseStream * 100 + 0);
    wall_noise_fine = field(0.5 * o.wall_noise_scale_mm, kWallNoiseStream * 100 + 1);
    mottle = field(o.mottle_scale_mm, kTextureStream * 100 + 0);
    vessel_warp = field(2.0 * o.vessel_scale_mm, kTextureStream * 100 + 2);
    vessel = field(o.vessel_scale_mm, kTextureStream * 100 + 3);
    vessel_fine = field(0.4 * o.vessel_scale_mm, kTextureStream * 100 + 4);
    bump = field(o.bump_scale_mm, kTextureStream * 100 + 5);
  }

  void build_mesh() {
    const int m = o.mesh_segments;
    cols = m + 1;
    column_theta.resize(cols);
    for (int j = 0; j < cols; ++j) column_theta[j] = kTwoPi * j / m;
    std::vector<Vec3> p(static_cast<size_t>(rings) * cols);
    for (int i = 0; i < rings; ++i) {
      for (int j = 0; j < m; ++j) p[static_cast<size_t>(i) * cols + j] = point(i, column_theta[j]);
      p[static_cast<size_t>(i) * cols + m] = p[static_cast<size_t>(i) * cols];
    }
    vertex_pos.resize(p.size() * 3);
    vertex_normal.resize(p.size() * 3);
    for (int i = 0; i < rings; ++i) {
      const int ip = std::min(i + 1, rings - 1), im = std::max(i - 1, 0);
      for (int j = 0; j < cols; ++j) {
        const int jp = (j + 1) % m, jm = (j + m - 1) % m;
        const Vec3 ds_dir = p[static_cast<size_t>(ip) * cols + j] - p[static_cast<size_t>(im) * cols + j];
        const Vec3 dt_dir = p[static_cast<size_t>(i) * cols + jp] - p[static_cast<size_t>(i) * cols + jm];
        // d/ds x d/dtheta points into the lumen for this parameterisation.
        const Vec3 nrm = normalized(cross(ds_dir, dt_dir));
        const size_t k = (static_cast<size_t>(i) * cols + j) * 3;
        const Vec3& q = p[static_cast<size_t>(i) * cols + j];
        vertex_pos[k] = static_cast<float>(q.x);
        vertex_pos[k + 1] = static_cast<float>(q.y);
        vertex_pos[k + 2] = static_cast<float>(q.z);
        vertex_normal[k] = static_cast<float>(nrm.x);
        vertex_normal[k + 1] = static_cast<float>(nrm.y);
        vertex_normal[k + 2] = static_cast<float>(nrm.z);
      }
    }
  }

  // Linear albedo of the mucosa at texture coordinates (s, theta); `relief` is the fine height
  // field's value there (its gradient tilts the normal), which also darkens the albedo slightly.
  Vec3 albedo(double s, double theta, double relief) const {
    const double y = theta / kTwoPi;
    const double mot = 0.65 * mottle.eval(s / o.mottle_scale_mm, y) + 0.35 * relief;
    // Domain warping bends the iso-lines into vessel-like curves.
    const double wx = vessel_warp.eval(s / (2.0 * o.vessel_scale_mm), y);
    const double wy = vessel_warp.eval(s / (2.0 * o.vessel_scale_mm) + 37.0, y + 0.5);
    const double big = vessel.eval(s / o.vessel_scale_mm + 0.8 * wx, y + 0.8 * wy / vessel.period());
    const double small =
        vessel_fine.eval(s / (0.4 * o.vessel_scale_mm) + 0.6 * wy, y + 0.6 * wx / vessel_fine.period());
    const double w2 = o.vessel_width * o.vessel_width;
    const double v = std::max(std::exp(-big * big / w2), 0.5 * std::exp(-small * small / w2));
    const double base = 1.0 + o.mottle_contrast * mot;
    const double loss = o.vessel_contrast * v;
    // Vessels absorb green and blue far more than red.
    return {o.albedo_rgb[0] * base * (1.0 - 0.35 * loss), o.albedo_rgb[1] * base * (1.0 - 0.9 * loss),
            o.albedo_rgb[2] * base * (1.0 - 0.8 * loss)};
  }

  double nearest_s(const Vec3& q) const {
    int best = 0;
    double best_d = std::numeric_limits<double>::max();
    for (int i = 0; i < rings; ++i) {
      const double d = norm2(c[i] - q);
      if (d < best_d) {
        best_d = d;
        best = i;
      }
    }
    return best * ds;
  }

  CentrelineFrame frame_at(double s) const {
    s = std::clamp(s, 0.0, (rings - 1) * ds);
    const int i = std::min(static_cast<int>(s / ds), rings - 2);
    const double f = s / ds - i;
    const Vec3 p = c[i] + (c[i + 1] - c[i]) * f;
    const Vec3 tt = normalized(t[i] + (t[i + 1] - t[i]) * f);
    Vec3 nn = n[i] + (n[i + 1] - n[i]) * f;
    nn = normalized(nn - tt * dot(nn, tt));
    const Vec3 bb = cross(tt, nn);
    return {p.array(), tt.array(), nn.array(), bb.array()};
  }
};

SyntheticColon::SyntheticColon(const ColonSceneOptions& options, uint64_t seed)
    : impl_(std::make_unique<Impl>()) {
  options.validate();
  auto& m = *impl_;
  m.o = options;
  m.seed = seed;
  m.ds = options.mesh_step_mm;
  Rng centreline_rng(mix_seed(seed, kCentrelineStream));
  m.build_centreline(centreline_rng);
  Rng radius_rng(mix_seed(seed, kRadiusStream));
  m.radius_curve = SmoothCurve(radius_rng, options.radius_wavelength_mm);
  Rng fold_rng(mix_seed(seed, kFoldStream));
  m.build_folds(fold_rng);
  m.build_textures();
  m.build_mesh();
}

SyntheticColon::~SyntheticColon() = default;
SyntheticColon::SyntheticColon(SyntheticColon&&) noexcept = default;
SyntheticColon& SyntheticColon::operator=(SyntheticColon&&) noexcept = default;

const ColonSceneOptions& SyntheticColon::options() const { return impl_->o; }
uint64_t SyntheticColon::seed() const { return impl_->seed; }

CentrelineFrame SyntheticColon::centreline(double s_mm) const { return impl_->frame_at(s_mm); }

double SyntheticColon::radius_mm(double s_mm, double theta) const {
  return impl_->radius(s_mm, theta);
}

std::array<double, 3> SyntheticColon::surface_point(double s_mm, double theta) const {
  const auto f = impl_->frame_at(s_mm);
  const double r = impl_->radius(s_mm, theta);
  const Vec3 p = Vec3(f.point) + (Vec3(f.normal) * std::cos(theta) + Vec3(f.binormal) * std::sin(theta)) * r;
  return p.array();
}

CameraPose SyntheticColon::camera_pose(const CameraPathOptions& path, double s) const {
  const auto& m = *impl_;
  Rng rng(mix_seed(mix_seed(m.seed, kPathStream), path.seed));
  const SmoothCurve off_n(rng, path.wavelength_mm), off_b(rng, path.wavelength_mm);
  const SmoothCurve yaw(rng, path.wavelength_mm), pitch(rng, path.wavelength_mm);
  const SmoothCurve roll(rng, 2.0 * path.wavelength_mm);
  const double roll0 = rng.uniform(-M_PI, M_PI);

  const auto f = m.frame_at(s);
  const double offset = path.lateral_offset * m.o.radius_mm;
  const Vec3 pos = Vec3(f.point) + Vec3(f.normal) * (offset * off_n(s)) + Vec3(f.binormal) * (offset * off_b(s));
  const Vec3 aim(m.frame_at(s + path.look_ahead_mm).point);
  Vec3 z = normalized(aim - pos);
  Vec3 x = normalized(Vec3(f.binormal) - z * dot(Vec3(f.binormal), z));
  Vec3 y = cross(z, x);
  const double deg = M_PI / 180.0;
  z = normalized(z + x * std::tan(path.wobble_deg * deg * yaw(s)) +
                 y * std::tan(path.wobble_deg * deg * pitch(s)));
  x = normalized(x - z * dot(x, z));
  y = cross(z, x);
  const double r = roll0 + path.roll_wobble_deg * deg * roll(s);
  const Vec3 xr = x * std::cos(r) + y * std::sin(r);
  const Vec3 yr = cross(z, xr);

  CameraPose pose;
  pose.rotation = {xr.x, yr.x, z.x, xr.y, yr.y, z.y, xr.z, yr.z, z.z};
  pose.position_mm = pos.array();
  return pose;
}

CameraPose SyntheticColon::path_pose(const CameraPathOptions& path, int64_t frame) const {
  return camera_pose(path, path.start_mm + static_cast<double>(frame) * path.step_mm);
}

double SyntheticColon::max_camera_s(const ColonRenderOptions& render) const {
  return impl_->o.length_mm - render.view_range_mm;
}

RenderedFrame SyntheticColon::render(const CameraPose& pose, const ColonRenderOptions& ro,
                                     uint64_t noise_seed) const {
  ro.validate();
  const auto& m = *impl_;
  const Intrinsics K = ro.resolved_intrinsics();
  const int64_t H = ro.height, W = ro.width;
  const double near = ro.near_mm;

  RenderedFrame out;
  out.height = H;
  out.width = W;
  out.K = K;
  out.pose = pose;
  out.rgb.assign(static_cast<size_t>(H * W * 3), 0);
  out.depth_mm.assign(static_cast<size_t>(H * W), 0.0f);

  // Camera point = R^T (world - position).
  const auto& R = pose.rotation;
  const Vec3 cam(pose.position_mm);
  const double s_cam = m.nearest_s(cam);
  const int i0 = std::max(0, static_cast<int>(std::floor((s_cam - 2.0 * m.o.radius_mm) / m.ds)));
  const int i1 = std::min(m.rings - 1, static_cast<int>(std::ceil((s_cam + ro.view_range_mm) / m.ds)));
  if (i1 <= i0) return out;

  std::vector<CamVertex> verts;
  verts.reserve(static_cast<size_t>(i1 - i0 + 1) * m.cols + 1024);
  for (int i = i0; i <= i1; ++i) {
    for (int j = 0; j < m.cols; ++j) {
      const size_t k = (static_cast<size_t>(i) * m.cols + j) * 3;
      const double px = m.vertex_pos[k] - cam.x, py = m.vertex_pos[k + 1] - cam.y,
                   pz = m.vertex_pos[k + 2] - cam.z;
      const double nx = m.vertex_normal[k], ny = m.vertex_normal[k + 1], nz = m.vertex_normal[k + 2];
      CamVertex v;
      v.x = R[0] * px + R[3] * py + R[6] * pz;
      v.y = R[1] * px + R[4] * py + R[7] * pz;
      v.z = R[2] * px + R[5] * py + R[8] * pz;
      v.nx = R[0] * nx + R[3] * ny + R[6] * nz;
      v.ny = R[1] * nx + R[4] * ny + R[7] * nz;
      v.nz = R[2] * nx + R[5] * ny + R[8] * nz;
      v.s = i * m.ds;
      v.theta = m.column_theta[j];
      if (v.z >= near) {
        v.u = K.fx * v.x / v.z + K.cx;
        v.v = K.fy * v.y / v.z + K.cy;
      } else {
        v.u = v.v = 0.0;
      }
      verts.push_back(v);
    }
  }

  std::vector<double> inv_z(static_cast<size_t>(H * W), 0.0);
  std::vector<int32_t> tri_of_pixel(static_cast<size_t>(H * W), -1);
  std::vector<std::array<int32_t, 3>> tris;
  tris.reserve(static_cast<size_t>(i1 - i0) * m.o.mesh_segments);
  // Inclusive edge test with a small tolerance: a pixel centre on an edge shared by two
  // triangles is never missed by both.
  constexpr double kEdgeTolerance = 1e-7;

  auto rasterise = [&](int32_t ia, int32_t ib, int32_t ic) {
    const CamVertex* a = &verts[ia];
    const CamVertex* b = &verts[ib];
    const CamVertex* c = &verts[ic];
    double area = (b->u - a->u) * (c->v - a->v) - (b->v - a->v) * (c->u - a->u);
    if (area < 0.0) {
      std::swap(b, c);
      area = -area;
    }
    if (!(area > 1e-12)) return;
    const double umin = std::min({a->u, b->u, c->u}), umax = std::max({a->u, b->u, c->u});
    const double vmin = std::min({a->v, b->v, c->v}), vmax = std::max({a->v, b->v, c->v});
    const int64_t x0 = std::max<int64_t>(0, static_cast<int64_t>(std::ceil(umin)));
    const int64_t x1 = std::min<int64_t>(W - 1, static_cast<int64_t>(std::floor(umax)));
    const int64_t y0 = std::max<int64_t>(0, static_cast<int64_t>(std::ceil(vmin)));
    const int64_t y1 = std::min<int64_t>(H - 1, static_cast<int64_t>(std::floor(vmax)));
    if (x0 > x1 || y0 > y1) return;
    const int32_t id = static_cast<int32_t>(tris.size());
    tris.push_back({ia, ib, ic});
    // w_a(p) = edge(b, c, p), etc.; each is linear in the pixel coordinates.
    // Per-column increments of the three edge functions.
    const double ax = b->v - c->v, bx = c->v - a->v, cx = a->v - b->v;
    const double inv_area = 1.0 / area;
    const double iza = inv_area / a->z, izb = inv_area / b->z, izc = inv_area / c->z;
    const double tol = -kEdgeTolerance * area;
    for (int64_t y = y0; y <= y1; ++y) {
      double wa = (c->u - b->u) * (y - b->v) - (c->v - b->v) * (x0 - b->u);
      double wb = (a->u - c->u) * (y - c->v) - (a->v - c->v) * (x0 - c->u);
      double wc = (b->u - a->u) * (y - a->v) - (b->v - a->v) * (x0 - a->u);
      double* zrow = &inv_z[static_cast<size_t>(y * W)];
      int32_t* trow = &tri_of_pixel[static_cast<size_t>(y * W)];
      for (int64_t x = x0; x <= x1; ++x) {
        if (wa >= tol && wb >= tol && wc >= tol) {
          const double iz = wa * iza + wb * izb + wc * izc;
          if (iz > zrow[x]) {
            zrow[x] = iz;
            trow[x] = id;
          }
        }
        wa += ax;
        wb += bx;
        wc += cx;
      }
    }
  };

  auto add_projected = [&](const CamVertex& v) {
    CamVertex p = v;
    p.u = K.fx * p.x / p.z + K.cx;
    p.v = K.fy * p.y / p.z + K.cy;
    verts.push_back(p);
    return static_cast<int32_t>(verts.size() - 1);
  };

  auto submit = [&](int32_t ia, int32_t ib, int32_t ic) {
    const CamVertex& a = verts[ia];
    const CamVertex& b = verts[ib];
    const CamVertex& c = verts[ic];
    // Back faces (camera behind the wall's inner side) are hidden by the closed tube.
    const double e1x = b.x - a.x, e1y = b.y - a.y, e1z = b.z - a.z;
    const double e2x = c.x - a.x, e2y = c.y - a.y, e2z = c.z - a.z;
    const double fnx = e1y * e2z - e1z * e2y, fny = e1z * e2x - e1x * e2z, fnz = e1x * e2y - e1y * e2x;
    if (a.x * fnx + a.y * fny + a.z * fnz >= 0.0) return;
    const int inside = (a.z >= near) + (b.z >= near) + (c.z >= near);
    if (inside == 0) return;
    if (inside == 3) {
      rasterise(ia, ib, ic);
      return;
    }
    // Clip against z = near (Sutherland-Hodgman on one plane), then fan-triangulate.
    const int32_t in_ids[3] = {ia, ib, ic};
    int32_t poly[4];
    int count = 0;
    for (int k = 0; k < 3; ++k) {
      const CamVertex p = verts[in_ids[k]];
      const CamVertex q = verts[in_ids[(k + 1) % 3]];
      const bool pin = p.z >= near, qin = q.z >= near;
      if (pin) poly[count++] = in_ids[k];
      if (pin != qin) poly[count++] = add_projected(lerp(p, q, (near - p.z) / (q.z - p.z)));
    }
    for (int k = 1; k + 1 < count; ++k) rasterise(poly[0], poly[k], poly[k + 1]);
  };

  const int cols = m.cols;
  for (int i = i0; i < i1; ++i) {
    for (int j = 0; j < m.o.mesh_segments; ++j) {
      const int32_t v00 = (i - i0) * cols + j, v10 = v00 + cols, v01 = v00 + 1, v11 = v10 + 1;
      submit(v00, v10, v01);
      submit(v10, v11, v01);
    }
  }

  // Shading: exact ray-plane intersection with the visible triangle of each pixel.
  const double inv_gamma = 1.0 / ro.gamma;
  const double spec_floor = ro.specular > 0.0 ? std::pow(kSpecularCutoff / ro.specular, 1.0 / ro.shininess) : 2.0;
  const double dref2 = ro.reference_distance_mm * ro.reference_distance_mm;
  // Without noise, 8-bit codes come from thresholds in linear space: code k is the number of
  // thresholds ((k - 0.5) / 255)^gamma at or below the value, i.e. round(255 * v^(1/gamma)).
  // A table of the code at the start of each of kCodeBins bins of [0, 1] leaves at most a few
  // threshold comparisons per value (the first bins span several dark codes).
  std::array<double, 256> code_threshold;
  for (int k = 1; k <= 255; ++k) code_threshold[k - 1] = std::pow((k - 0.5) / 255.0, ro.gamma);
  code_threshold[255] = std::numeric_limits<double>::infinity();
  std::vector<uint8_t> code_at_bin(kCodeBins + 1);
  for (int i = 0, k = 0; i <= kCodeBins; ++i) {
    while (k < 255 && code_threshold[k] <= static_cast<double>(i) / kCodeBins) ++k;
    code_at_bin[i] = static_cast<uint8_t>(k);
  }
  // Rays that leave the rendered stretch of tube see the dim far lumen, not black.
  const double far_fall = ro.exposure * dref2 / (ro.view_range_mm * ro.view_range_mm);
  const double background[3] = {far_fall * m.o.albedo_rgb[0], far_fall * m.o.albedo_rgb[1],
                                far_fall * m.o.albedo_rgb[2]};
  const double half_vignetting = 0.5 * ro.vignetting_exponent;
  const bool integer_vignetting = half_vignetting == std::floor(half_vignetting) && half_vignetting <= 8.0;
  for (int64_t y = 0; y < H; ++y) {
    for (int64_t x = 0; x < W; ++x) {
      const size_t pix = static_cast<size_t>(y * W + x);
      const int32_t id = tri_of_pixel[pix];
      const double xn = (x - K.cx) / K.fx, yn = (y - K.cy) / K.fy;
      double lin[3] = {background[0], background[1], background[2]};
      if (id >= 0) {
        const auto& tri = tris[id];
        const CamVertex& a = verts[tri[0]];
        const CamVertex& b = verts[tri[1]];
        const CamVertex& c = verts[tri[2]];
        const Vec3 pa(a.x, a.y, a.z), e1 = Vec3(b.x, b.y, b.z) - pa, e2 = Vec3(c.x, c.y, c.z) - pa;
        const Vec3 fn = cross(e1, e2);
        const double fn2 = norm2(fn);
        const Vec3 d(xn, yn, 1.0);
        const double denom = dot(fn, d);
        // A ray in the triangle's plane (grazing) falls back to the rasteriser's depth.
        const double z = std::abs(denom) > 1e-12 * std::sqrt(fn2) ? dot(fn, pa) / denom : 1.0 / inv_z[pix];
        const Vec3 p = d * z;
        double lb = dot(cross(p - pa, e2), fn) / fn2;
        double lc = dot(cross(e1, p - pa), fn) / fn2;
        lb = std::clamp(lb, 0.0, 1.0);
        lc = std::clamp(lc, 0.0, 1.0 - lb);
        const double la = 1.0 - lb - lc;
        Vec3 nrm = normalized(Vec3(a.nx, a.ny, a.nz) * la + Vec3(b.nx, b.ny, b.nz) * lb +
                              Vec3(c.nx, c.ny, c.nz) * lc);
        const double s = a.s * la + b.s * lb + c.s * lc;
        const double theta = a.theta * la + b.theta * lb + c.theta * lc;
        // Micro-relief: tilt the normal against the gradient of a fine height field, taken
        // along the surface's s and theta directions (from the triangle's texture coordinates).
        double gs, gt;
        const double relief = m.bump.eval_grad(s / m.o.bump_scale_mm, theta / kTwoPi, gs, gt);
        if (m.o.bump_slope > 0.0) {
          const double ds1 = b.s - a.s, dt1 = b.theta - a.theta, ds2 = c.s - a.s, dt2 = c.theta - a.theta;
          const double det = ds1 * dt2 - ds2 * dt1;
          if (std::abs(det) > 1e-12) {
            const Vec3 dp_ds = (e1 * dt2 - e2 * dt1) * (1.0 / det);
            const Vec3 dp_dt = (e2 * ds1 - e1 * ds2) * (1.0 / det);
            // Height gradient per mm along the two directions.
            const double hs = gs / m.o.bump_scale_mm, ht = gt / (kTwoPi * m.o.radius_mm);
            const Vec3 ts = normalized(dp_ds), tt = normalized(dp_dt);
            nrm = normalized(nrm - (ts * hs + tt * ht) * (m.o.bump_slope * m.o.bump_scale_mm));
          }
        }
        const double r2 = norm2(p);
        const double ndotl = std::max(0.0, -dot(nrm, p) / std::sqrt(r2));
        const double spec = ndotl > spec_floor ? ro.specular * std::pow(ndotl, ro.shininess) : 0.0;
        const Vec3 alb = m.albedo(s, theta, relief);
        const double fall = ro.exposure * dref2 / r2;
        const double al[3] = {alb.x, alb.y, alb.z};
        for (int ch = 0; ch < 3; ++ch) lin[ch] = fall * (al[ch] * ndotl + spec) + ro.ambient * al[ch];
        if (z <= ro.max_depth_mm) out.depth_mm[pix] = static_cast<float>(z);
      }
      double vig = 1.0;
      if (ro.vignetting_exponent > 0.0) {
        const double q = 1.0 + xn * xn + yn * yn;
        if (integer_vignetting) {
          for (int k = 0; k < static_cast<int>(half_vignetting); ++k) vig /= q;
        } else {
          vig = std::pow(q, -half_vignetting);
        }
      }
      for (int ch = 0; ch < 3; ++ch) {
        const double v = lin[ch] * vig;
        int code;
        if (ro.sensor_noise > 0.0) {
          Rng noise(mix_seed(noise_seed, pix * 3 + ch));
          const double g = std::pow(std::clamp(v, 0.0, 1.0), inv_gamma) + ro.sensor_noise * noise.normal();
          code = static_cast<int>(std::clamp(g, 0.0, 1.0) * 255.0 + 0.5);
        } else {
          const double c = std::clamp(v, 0.0, 1.0);
          code = code_at_bin[static_cast<size_t>(c * kCodeBins)];
          while (c >= code_threshold[code]) ++code;
        }
        out.rgb[pix * 3 + ch] = static_cast<uint8_t>(code);
      }
    }
  }
  return out;
}

DepthSample to_depth_sample(const RenderedFrame& frame, std::string id) {
  DepthSample s;
  auto rgb = torch::from_blob(const_cast<uint8_t*>(frame.rgb.data()), {frame.height, frame.width, 3},
                              torch::kUInt8);
  s.rgb = rgb.permute({2, 0, 1}).to(torch::kFloat32).div_(255.0f).contiguous();
  s.gt_depth_mm = torch::from_blob(const_cast<float*>(frame.depth_mm.data()),
                                   {1, frame.height, frame.width}, torch::kFloat32)
                      .clone();
  s.sparse_depth_mm = torch::zeros_like(s.gt_depth_mm);
  s.K = frame.K;
  s.id = std::move(id);
  return s;
}

}  // namespace endoddc::data
