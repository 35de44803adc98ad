#include "endoddc/data/transforms.h"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

#include "cv_tensor.h"
#include "endoddc/data/data_error.h"

namespace endoddc::data {
namespace {

// A resampled pixel is valid when at least this much weight came from valid pixels.
constexpr float kMinValidWeight = 1e-6f;

DepthSample checked(const DepthSample& s) {
  TORCH_CHECK(s.rgb.defined() && s.rgb.dim() == 3 && s.rgb.size(0) == 3 &&
                  s.rgb.scalar_type() == torch::kFloat32 && s.rgb.device().is_cpu(),
              "transform: rgb must be a CPU float32 [3,H,W] tensor");
  TORCH_CHECK(s.gt_depth_mm.defined() && s.gt_depth_mm.dim() == 3 && s.gt_depth_mm.size(0) == 1 &&
                  s.gt_depth_mm.size(1) == s.rgb.size(1) && s.gt_depth_mm.size(2) == s.rgb.size(2) &&
                  s.gt_depth_mm.scalar_type() == torch::kFloat32,
              "transform: gt_depth_mm must be a float32 [1,H,W] tensor matching rgb");
  if (s.sparse_depth_mm.defined()) {
    TORCH_CHECK(s.sparse_depth_mm.sizes() == s.gt_depth_mm.sizes() &&
                    s.sparse_depth_mm.scalar_type() == torch::kFloat32,
                "transform: sparse_depth_mm must be float32 and match gt_depth_mm");
  }
  DepthSample c = s;
  c.rgb = s.rgb.contiguous();
  c.gt_depth_mm = s.gt_depth_mm.contiguous();
  if (s.sparse_depth_mm.defined()) c.sparse_depth_mm = s.sparse_depth_mm.contiguous();
  return c;
}

int rgb_interpolation(int64_t h, int64_t w, int64_t nh, int64_t nw) {
  return (nh <= h && nw <= w && (nh < h || nw < w)) ? cv::INTER_AREA : cv::INTER_LINEAR;
}

torch::Tensor resize_map(const torch::Tensor& t, int64_t nh, int64_t nw, int interpolation) {
  return map_planes(t, nh, nw, [&](const cv::Mat& src, cv::Mat& dst) {
    cv::resize(src, dst, dst.size(), 0, 0, interpolation);
  });
}

torch::Tensor resize_depth(const torch::Tensor& depth, int64_t nh, int64_t nw, DepthInterpolation mode) {
  const int linear = rgb_interpolation(depth.size(1), depth.size(2), nh, nw);
  switch (mode) {
    case DepthInterpolation::kNearest:
      return resize_map(depth, nh, nw, cv::INTER_NEAREST_EXACT);
    case DepthInterpolation::kLinear:
      return resize_map(depth, nh, nw, linear);
    case DepthInterpolation::kLinearValid: {
      const auto valid = (depth > 0).to(torch::kFloat32);
      const auto num = resize_map(depth * valid, nh, nw, linear);
      const auto den = resize_map(valid, nh, nw, linear);
      return torch::where(den > kMinValidWeight, num / den.clamp_min(kMinValidWeight),
                          torch::zeros_like(num));
    }
  }
  TORCH_CHECK(false, "resize: unknown depth interpolation");
}

torch::Tensor crop_map(const torch::Tensor& t, int64_t top, int64_t left, int64_t h, int64_t w) {
  auto out = torch::zeros({t.size(0), h, w}, t.options());
  const int64_t y0 = std::max<int64_t>(0, top), y1 = std::min<int64_t>(t.size(1), top + h);
  const int64_t x0 = std::max<int64_t>(0, left), x1 = std::min<int64_t>(t.size(2), left + w);
  if (y1 > y0 && x1 > x0) {
    out.narrow(1, y0 - top, y1 - y0)
        .narrow(2, x0 - left, x1 - x0)
        .copy_(t.narrow(1, y0, y1 - y0).narrow(2, x0, x1 - x0));
  }
  return out;
}

// torchvision's CenterCrop offset along one axis (Python's round() rounds halves to even).
int64_t center_offset(int64_t size, int64_t crop_size) {
  if (crop_size > size) return -((crop_size - size) / 2);
  const int64_t d = size - crop_size;
  if (d % 2 == 0) return d / 2;
  const int64_t k = d / 2;  // d / 2 = k + 0.5
  return k % 2 == 0 ? k : k + 1;
}

torch::Tensor grey(const torch::Tensor& rgb) {  // [1,H,W]
  return (0.299 * rgb[0] + 0.587 * rgb[1] + 0.114 * rgb[2]).unsqueeze(0);
}

}  // namespace

DepthSample resize(const DepthSample& sample, int64_t height, int64_t width, DepthInterpolation depth) {
  TORCH_CHECK(height > 0 && width > 0, "resize: size must be positive");
  DepthSample s = checked(sample);
  const int64_t h = s.rgb.size(1), w = s.rgb.size(2);
  DepthSample out = s;
  out.rgb = resize_map(s.rgb, height, width, rgb_interpolation(h, w, height, width)).clamp_(0.0, 1.0);
  out.gt_depth_mm = resize_depth(s.gt_depth_mm, height, width, depth);
  if (s.sparse_depth_mm.defined()) {
    out.sparse_depth_mm = resize_map(s.sparse_depth_mm, height, width, cv::INTER_NEAREST_EXACT);
  }
  out.K = s.K.resized(w, h, width, height);
  return out;
}

DepthSample resize_short_side(const DepthSample& sample, int64_t short_side, DepthInterpolation depth) {
  TORCH_CHECK(short_side > 0, "resize_short_side: size must be positive");
  TORCH_CHECK(sample.rgb.defined() && sample.rgb.dim() == 3, "resize_short_side: rgb must be [3,H,W]");
  const int64_t h = sample.rgb.size(1), w = sample.rgb.size(2);
  if (h <= w) {
    return resize(sample, short_side, static_cast<int64_t>(static_cast<double>(short_side) * w / h), depth);
  }
  return resize(sample, static_cast<int64_t>(static_cast<double>(short_side) * h / w), short_side, depth);
}

DepthSample crop(const DepthSample& sample, int64_t top, int64_t left, int64_t height, int64_t width) {
  TORCH_CHECK(height > 0 && width > 0, "crop: size must be positive");
  DepthSample s = checked(sample);
  DepthSample out = s;
  out.rgb = crop_map(s.rgb, top, left, height, width);
  out.gt_depth_mm = crop_map(s.gt_depth_mm, top, left, height, width);
  if (s.sparse_depth_mm.defined()) out.sparse_depth_mm = crop_map(s.sparse_depth_mm, top, left, height, width);
  out.K = s.K.cropped(left, top);
  return out;
}

DepthSample center_crop(const DepthSample& sample, int64_t height, int64_t width) {
  TORCH_CHECK(sample.rgb.defined() && sample.rgb.dim() == 3, "center_crop: rgb must be [3,H,W]");
  return crop(sample, center_offset(sample.rgb.size(1), height), center_offset(sample.rgb.size(2), width),
              height, width);
}

DepthSample hflip(const DepthSample& sample) {
  DepthSample s = checked(sample);
  DepthSample out = s;
  out.rgb = s.rgb.flip({2}).contiguous();
  out.gt_depth_mm = s.gt_depth_mm.flip({2}).contiguous();
  if (s.sparse_depth_mm.defined()) out.sparse_depth_mm = s.sparse_depth_mm.flip({2}).contiguous();
  out.K.cx = static_cast<double>(s.rgb.size(2) - 1) - s.K.cx;
  return out;
}

DepthSample rotate(const DepthSample& sample, double angle_deg, bool linear_rgb) {
  DepthSample s = checked(sample);
  const double a = angle_deg * M_PI / 180.0, c = std::cos(a), sn = std::sin(a);
  const auto& K = s.K;
  TORCH_CHECK(K.fx > 0 && K.fy > 0, "rotate: intrinsics need positive focal lengths");
  // Pixel map K Rz K^-1 of the camera rolled about its optical axis.
  const cv::Matx23d m(c, sn * K.fx / K.fy, K.cx - c * K.cx - sn * K.fx / K.fy * K.cy,
                      -sn * K.fy / K.fx, c, K.cy + sn * K.fy / K.fx * K.cx - c * K.cy);
  auto warp = [&](const torch::Tensor& t, int interpolation) {
    return map_planes(t, t.size(1), t.size(2), [&](const cv::Mat& src, cv::Mat& dst) {
      cv::warpAffine(src, dst, m, dst.size(), interpolation, cv::BORDER_CONSTANT, cv::Scalar(0));
    });
  };
  DepthSample out = s;
  out.rgb = warp(s.rgb, linear_rgb ? cv::INTER_LINEAR : cv::INTER_NEAREST).clamp_(0.0, 1.0);
  out.gt_depth_mm = warp(s.gt_depth_mm, cv::INTER_NEAREST);
  if (s.sparse_depth_mm.defined()) out.sparse_depth_mm = warp(s.sparse_depth_mm, cv::INTER_NEAREST);
  return out;
}

DepthSample scale_depth(const DepthSample& sample, double s) {
  TORCH_CHECK(s > 0.0 && std::isfinite(s), "scale_depth: factor must be positive");
  DepthSample out = checked(sample);
  out.gt_depth_mm = out.gt_depth_mm / s;
  if (out.sparse_depth_mm.defined()) out.sparse_depth_mm = out.sparse_depth_mm / s;
  return out;
}

DepthSample scale(const DepthSample& sample, double s, DepthInterpolation depth) {
  TORCH_CHECK(s > 0.0 && std::isfinite(s), "scale: factor must be positive");
  TORCH_CHECK(sample.rgb.defined() && sample.rgb.dim() == 3, "scale: rgb must be [3,H,W]");
  const auto h = std::max<int64_t>(1, std::llround(sample.rgb.size(1) * s));
  const auto w = std::max<int64_t>(1, std::llround(sample.rgb.size(2) * s));
  return scale_depth(resize(sample, h, w, depth), s);
}

DepthSample color_jitter(const DepthSample& sample, const ColorJitter& jitter) {
  DepthSample out = checked(sample);
  auto rgb = out.rgb;
  for (int step : jitter.order) {
    switch (step) {
      case 0:
        rgb = (rgb * jitter.brightness).clamp(0.0, 1.0);
        break;
      case 1: {
        const auto mean = grey(rgb).mean();
        rgb = (mean + jitter.contrast * (rgb - mean)).clamp(0.0, 1.0);
        break;
      }
      case 2: {
        const auto g = grey(rgb);
        rgb = (g + jitter.saturation * (rgb - g)).clamp(0.0, 1.0);
        break;
      }
      default:
        TORCH_CHECK(false, "color_jitter: order entries must be 0, 1 or 2");
    }
  }
  out.rgb = rgb.contiguous();
  return out;
}

EvalPreprocess::EvalPreprocess(EvalPreprocessOptions options) : options_(options) {
  if (options_.short_side <= 0 || options_.crop_height <= 0 || options_.crop_width <= 0) {
    throw DataError("EvalPreprocessOptions", "short_side and crop sizes must be positive");
  }
}

DepthSample EvalPreprocess::apply(const DepthSample& sample, Rng&) const {
  return center_crop(resize_short_side(sample, options_.short_side, options_.depth), options_.crop_height,
                     options_.crop_width);
}

TrainAugmentation::TrainAugmentation(TrainAugmentationOptions options) : options_(options) {
  const auto& o = options_;
  if (!(o.hflip_probability >= 0.0 && o.hflip_probability <= 1.0) || o.max_rotation_deg < 0.0 ||
      !(o.min_scale > 0.0 && o.max_scale >= o.min_scale) || o.brightness < 0.0 || o.brightness > 1.0 ||
      o.contrast < 0.0 || o.contrast > 1.0 || o.saturation < 0.0 || o.saturation > 1.0 ||
      o.short_side <= 0 || o.crop_height <= 0 || o.crop_width <= 0) {
    throw DataError("TrainAugmentationOptions",
                    "need probability in [0,1], rotation >= 0, 0 < min_scale <= max_scale, jitter in "
                    "[0,1] and positive sizes");
  }
}

AugmentationDraw TrainAugmentation::draw(Rng& rng) const {
  const auto& o = options_;
  AugmentationDraw d;
  d.flip = rng.bernoulli(o.hflip_probability);
  d.angle_deg = rng.uniform(-o.max_rotation_deg, o.max_rotation_deg);
  d.scale = rng.uniform(o.min_scale, o.max_scale);
  d.jitter.brightness = rng.uniform(1.0 - o.brightness, 1.0 + o.brightness);
  d.jitter.contrast = rng.uniform(1.0 - o.contrast, 1.0 + o.contrast);
  d.jitter.saturation = rng.uniform(1.0 - o.saturation, 1.0 + o.saturation);
  d.jitter.order = {0, 1, 2};
  for (int i = 2; i > 0; --i) std::swap(d.jitter.order[i], d.jitter.order[rng.below(i + 1)]);
  return d;
}

DepthSample TrainAugmentation::apply(const DepthSample& sample, const AugmentationDraw& d) const {
  const auto& o = options_;
  DepthSample s = d.flip ? hflip(sample) : sample;
  if (d.angle_deg != 0.0) s = rotate(s, d.angle_deg);
  s = resize_short_side(s, static_cast<int64_t>(o.short_side * d.scale), o.depth);
  s = scale_depth(s, d.scale);
  s = color_jitter(s, d.jitter);
  return center_crop(s, o.crop_height, o.crop_width);
}

DepthSample TrainAugmentation::apply(const DepthSample& sample, Rng& rng) const {
  return apply(sample, draw(rng));
}

}  // namespace endoddc::data
