#include "endoddc/data/sparse_sampling.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "cv_tensor.h"
#include "endoddc/data/data_error.h"

namespace endoddc::data {
namespace {

torch::Tensor cpu_depth(const torch::Tensor& depth, const char* what) {
  TORCH_CHECK(depth.defined() && depth.dim() == 3 && depth.size(0) == 1, what,
              ": depth must be [1,H,W], got ", depth.defined() ? depth.sizes() : c10::IntArrayRef{});
  TORCH_CHECK(depth.is_floating_point(), what, ": depth must be floating point");
  return depth.to(torch::kCPU, torch::kFloat32).contiguous();
}

bool valid(float v) { return v > kValidDepthThresholdMm; }

// Measures pixel (x, y) into out if the GT there is valid.
void measure(const float* gt, float* out, int64_t w, int64_t x, int64_t y) {
  const int64_t i = y * w + x;
  if (valid(gt[i])) out[i] = gt[i];
}

}  // namespace

torch::Tensor sample_uniform(const torch::Tensor& gt_depth_mm, int64_t count, Rng& rng) {
  TORCH_CHECK(count >= 0, "sample_uniform: count must be >= 0");
  const auto gt = cpu_depth(gt_depth_mm, "sample_uniform");
  auto out = torch::zeros_like(gt);
  const float* g = gt.data_ptr<float>();
  float* o = out.data_ptr<float>();
  std::vector<int64_t> idx;
  for (int64_t i = 0; i < gt.numel(); ++i) {
    if (valid(g[i])) idx.push_back(i);
  }
  // A partial Fisher-Yates shuffle gives exactly the first k entries of a uniform permutation.
  const auto n = static_cast<int64_t>(idx.size());
  const int64_t k = std::min(count, n);
  for (int64_t i = 0; i < k; ++i) {
    const auto j = i + static_cast<int64_t>(rng.below(static_cast<uint64_t>(n - i)));
    std::swap(idx[i], idx[j]);
    o[idx[i]] = g[idx[i]];
  }
  return out.to(gt_depth_mm.device());
}

torch::Tensor sample_grid(const torch::Tensor& gt_depth_mm, const GridPatternOptions& opt, Rng& rng) {
  if (opt.rows <= 0 || opt.cols <= 0 || !(opt.fov_fraction > 0.0 && opt.fov_fraction <= 1.0) ||
      opt.jitter_px < 0.0) {
    throw DataError("GridPatternOptions", "need rows, cols > 0, fov_fraction in (0, 1], jitter_px >= 0");
  }
  const auto gt = cpu_depth(gt_depth_mm, "sample_grid");
  auto out = torch::zeros_like(gt);
  const int64_t h = gt.size(1), w = gt.size(2);
  const double top = -0.5 + 0.5 * (1.0 - opt.fov_fraction) * h;
  const double left = -0.5 + 0.5 * (1.0 - opt.fov_fraction) * w;
  for (int64_t r = 0; r < opt.rows; ++r) {
    for (int64_t c = 0; c < opt.cols; ++c) {
      double y = top + (r + 0.5) / opt.rows * opt.fov_fraction * h;
      double x = left + (c + 0.5) / opt.cols * opt.fov_fraction * w;
      if (opt.jitter_px > 0.0) {
        x += rng.uniform(-opt.jitter_px, opt.jitter_px);
        y += rng.uniform(-opt.jitter_px, opt.jitter_px);
      }
      const auto px = std::clamp<int64_t>(std::llround(x), 0, w - 1);
      const auto py = std::clamp<int64_t>(std::llround(y), 0, h - 1);
      measure(gt.data_ptr<float>(), out.data_ptr<float>(), w, px, py);
    }
  }
  return out.to(gt_depth_mm.device());
}

torch::Tensor sample_spots(const torch::Tensor& gt_depth_mm, const SpotPatternOptions& opt, Rng& rng) {
  if (!(opt.spacing_px >= 1.0) || opt.radius_px < 0.0 || !(opt.fov_radius_fraction > 0.0) ||
      opt.jitter_px < 0.0) {
    throw DataError("SpotPatternOptions",
                    "need spacing_px >= 1, radius_px >= 0, fov_radius_fraction > 0, jitter_px >= 0");
  }
  const auto gt = cpu_depth(gt_depth_mm, "sample_spots");
  auto out = torch::zeros_like(gt);
  const float* g = gt.data_ptr<float>();
  float* o = out.data_ptr<float>();
  const int64_t h = gt.size(1), w = gt.size(2);
  const double dy = opt.spacing_px * std::sqrt(3.0) / 2.0;
  const double phase_x = rng.uniform(0.0, opt.spacing_px);
  const double phase_y = rng.uniform(0.0, 2.0 * dy);
  const double cx = 0.5 * (w - 1), cy = 0.5 * (h - 1);
  const double fov = opt.fov_radius_fraction * 0.5 * std::hypot(static_cast<double>(h), static_cast<double>(w));
  const int64_t first_row = static_cast<int64_t>(std::floor((-phase_y - opt.radius_px) / dy)) - 1;
  const int64_t last_row = static_cast<int64_t>(std::ceil((h - phase_y + opt.radius_px) / dy)) + 1;
  for (int64_t r = first_row; r <= last_row; ++r) {
    const double row_shift = (r % 2 != 0) ? 0.5 * opt.spacing_px : 0.0;
    const double y_row = phase_y + r * dy;
    const int64_t first_col = static_cast<int64_t>(std::floor((-phase_x - row_shift - opt.radius_px) / opt.spacing_px)) - 1;
    const int64_t last_col = static_cast<int64_t>(std::ceil((w - phase_x - row_shift + opt.radius_px) / opt.spacing_px)) + 1;
    for (int64_t c = first_col; c <= last_col; ++c) {
      double x = phase_x + row_shift + c * opt.spacing_px;
      double y = y_row;
      if (opt.jitter_px > 0.0) {
        x += rng.uniform(-opt.jitter_px, opt.jitter_px);
        y += rng.uniform(-opt.jitter_px, opt.jitter_px);
      }
      if (std::hypot(x - cx, y - cy) > fov) continue;
      if (opt.radius_px == 0.0) {
        const auto px = std::llround(x), py = std::llround(y);
        if (px >= 0 && px < w && py >= 0 && py < h) measure(g, o, w, px, py);
        continue;
      }
      const auto x0 = std::max<int64_t>(0, static_cast<int64_t>(std::ceil(x - opt.radius_px)));
      const auto x1 = std::min<int64_t>(w - 1, static_cast<int64_t>(std::floor(x + opt.radius_px)));
      const auto y0 = std::max<int64_t>(0, static_cast<int64_t>(std::ceil(y - opt.radius_px)));
      const auto y1 = std::min<int64_t>(h - 1, static_cast<int64_t>(std::floor(y + opt.radius_px)));
      const double r2 = opt.radius_px * opt.radius_px;
      for (int64_t py = y0; py <= y1; ++py) {
        for (int64_t px = x0; px <= x1; ++px) {
          if ((px - x) * (px - x) + (py - y) * (py - y) <= r2) measure(g, o, w, px, py);
        }
      }
    }
  }
  return out.to(gt_depth_mm.device());
}

torch::Tensor sample_stereo(const torch::Tensor& gt_depth_mm, const torch::Tensor& rgb,
                            const StereoPatternOptions& opt, Rng& rng) {
  if (opt.window < 3 || opt.window % 2 == 0 || opt.min_texture < 0.0 || opt.max_intensity <= 0.0 ||
      opt.max_relative_depth_step <= 0.0 || !(opt.density > 0.0 && opt.density <= 1.0) || opt.target_count < 0) {
    throw DataError("StereoPatternOptions",
                    "need an odd window >= 3, min_texture >= 0, max_intensity > 0, "
                    "max_relative_depth_step > 0, density in (0, 1] and target_count >= 0");
  }
  const auto gt = cpu_depth(gt_depth_mm, "sample_stereo");
  const int64_t h = gt.size(1), w = gt.size(2);
  TORCH_CHECK(rgb.defined() && rgb.dim() == 3 && rgb.size(0) == 3 && rgb.size(1) == h && rgb.size(2) == w,
              "sample_stereo: rgb must be [3,", h, ",", w, "]");
  const auto colour = rgb.to(torch::kCPU, torch::kFloat32).contiguous();
  const auto grey = (0.299 * colour[0] + 0.587 * colour[1] + 0.114 * colour[2]).unsqueeze(0).contiguous();
  const auto brightest = std::get<0>(colour.max(0, true)).contiguous();

  const cv::Mat g = float_plane(grey, 0);
  cv::Mat mean, mean_sq;
  const cv::Size win(static_cast<int>(opt.window), static_cast<int>(opt.window));
  cv::blur(g, mean, win, cv::Point(-1, -1), cv::BORDER_REFLECT);
  cv::blur(g.mul(g), mean_sq, win, cv::Point(-1, -1), cv::BORDER_REFLECT);
  // A highlight spoils matching over the whole matching window round it.
  cv::Mat specular = float_plane(brightest, 0) > opt.max_intensity;
  cv::dilate(specular, specular, cv::getStructuringElement(cv::MORPH_RECT, win));

  auto out = torch::zeros_like(gt);
  const float* d = gt.data_ptr<float>();
  float* o = out.data_ptr<float>();
  std::vector<int64_t> matchable;  // raster order; used with target_count only
  for (int64_t y = 0; y < h; ++y) {
    for (int64_t x = 0; x < w; ++x) {
      const int64_t i = y * w + x;
      if (!valid(d[i])) continue;
      const float m = mean.at<float>(static_cast<int>(y), static_cast<int>(x));
      const double var = mean_sq.at<float>(static_cast<int>(y), static_cast<int>(x)) - m * m;
      if (std::sqrt(std::max(0.0, var)) < opt.min_texture) continue;
      if (specular.at<uint8_t>(static_cast<int>(y), static_cast<int>(x))) continue;
      bool edge = false;
      const int64_t nb[4][2] = {{x - 1, y}, {x + 1, y}, {x, y - 1}, {x, y + 1}};
      for (const auto& q : nb) {
        if (q[0] < 0 || q[0] >= w || q[1] < 0 || q[1] >= h) continue;
        const float dn = d[q[1] * w + q[0]];
        if (!valid(dn) || std::abs(dn - d[i]) > opt.max_relative_depth_step * d[i]) edge = true;
      }
      if (edge) continue;
      if (opt.target_count > 0) {
        matchable.push_back(i);
        continue;
      }
      if (opt.density < 1.0 && !rng.bernoulli(opt.density)) continue;
      o[i] = d[i];
    }
  }
  // A partial Fisher-Yates shuffle: the first k of a uniform permutation of the matchable pixels.
  const auto n = static_cast<int64_t>(matchable.size());
  const int64_t k = std::min(opt.target_count, n);
  for (int64_t j = 0; j < k; ++j) {
    const auto pick = j + static_cast<int64_t>(rng.below(static_cast<uint64_t>(n - j)));
    std::swap(matchable[j], matchable[pick]);
    o[matchable[j]] = d[matchable[j]];
  }
  return out.to(gt_depth_mm.device());
}

torch::Tensor add_depth_noise(const torch::Tensor& sparse_depth_mm, const DepthNoiseOptions& opt, Rng& rng) {
  if (opt.sigma_mm < 0.0 || opt.relative < 0.0 || !(opt.outlier_fraction >= 0.0 && opt.outlier_fraction <= 1.0)) {
    throw DataError("DepthNoiseOptions", "need sigma_mm, relative >= 0 and outlier_fraction in [0, 1]");
  }
  auto out = cpu_depth(sparse_depth_mm, "add_depth_noise").clone();
  float* o = out.data_ptr<float>();
  for (int64_t i = 0; i < out.numel(); ++i) {
    if (!valid(o[i])) continue;
    const double z = o[i];
    double noisy;
    if (opt.outlier_fraction > 0.0 && rng.bernoulli(opt.outlier_fraction)) {
      noisy = (1.0 - rng.uniform()) * 2.0 * z;
    } else {
      noisy = z + (opt.sigma_mm + opt.relative * z) * rng.normal();
    }
    // A measurement never turns into "missing": keep it positive.
    o[i] = static_cast<float>(std::max(noisy, 0.01 * z));
  }
  return out.to(sparse_depth_mm.device());
}

torch::Tensor random_mask_out(const torch::Tensor& sparse_depth_mm, double rate, Rng& rng) {
  if (!(rate >= 0.0 && rate <= 1.0)) throw DataError("random_mask_out", "rate must be in [0, 1]");
  if (!rng.bernoulli(rate)) return sparse_depth_mm;
  const double keep = rng.uniform();
  auto out = cpu_depth(sparse_depth_mm, "random_mask_out").clone();
  float* o = out.data_ptr<float>();
  for (int64_t i = 0; i < out.numel(); ++i) {
    if (o[i] != 0.0f && !rng.bernoulli(keep)) o[i] = 0.0f;
  }
  return out.to(sparse_depth_mm.device());
}

torch::Tensor simulate_sparse_depth(const DepthSample& sample, const SparseSamplerOptions& opt, Rng& rng) {
  torch::Tensor sparse;
  switch (opt.pattern) {
    case SparseSamplerOptions::Pattern::kUniform:
      sparse = sample_uniform(sample.gt_depth_mm, opt.uniform_count, rng);
      break;
    case SparseSamplerOptions::Pattern::kGrid:
      sparse = sample_grid(sample.gt_depth_mm, opt.grid, rng);
      break;
    case SparseSamplerOptions::Pattern::kSpots:
      sparse = sample_spots(sample.gt_depth_mm, opt.spots, rng);
      break;
    case SparseSamplerOptions::Pattern::kStereo:
      sparse = sample_stereo(sample.gt_depth_mm, sample.rgb, opt.stereo, rng);
      break;
  }
  if (opt.noise) sparse = add_depth_noise(sparse, *opt.noise, rng);
  if (opt.mask_out_rate > 0.0) sparse = random_mask_out(sparse, opt.mask_out_rate, rng);
  return sparse;
}

}  // namespace endoddc::data
