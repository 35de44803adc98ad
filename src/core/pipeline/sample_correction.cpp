#include "endoddc/pipeline/sample_correction.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "endoddc/common/depth_constants.h"
#include "endoddc/data/triangulated_fill.h"
#include "endoddc/io/config_error.h"

namespace endoddc::pipeline {
namespace {

constexpr double kNoWeight = 1e-20;
// The ring round a sample whose network depth stands for the network's estimate there, in
// network pixels.
constexpr double kRingNetworkPixels = 1.5;
constexpr double kRingTrustedShare = 0.8, kRingIgnoredShare = 0.5;

// Three box passes of radius k have the variance k (k + 1) of a Gaussian: the radius whose
// cascade has about sigma^2.
int64_t box_radius(double sigma_px) {
  return std::max<int64_t>(1, std::llround(0.5 * (std::sqrt(1.0 + 4.0 * sigma_px * sigma_px) - 1.0)));
}

// Mean over a window of 2k+1 along `dim` (2 or 3 of [C,1,H,W]), zeros outside the frame (num and
// den see the same border, so their ratio stays a proper weighted mean). The running sums run
// along one row or column only, so float32 keeps them exact to ~1e-3 mm.
torch::Tensor box_mean(const torch::Tensor& x, int64_t k, int64_t dim) {
  const int64_t n = x.size(dim);
  auto shape = x.sizes().vec();
  const auto sums = x.cumsum(dim);
  // table[j] = sum of x[0 .. j - k - 1], flat at 0 before the frame and at the total after it.
  shape[dim] = k + 1;
  const auto before = torch::zeros(shape, x.options());
  shape[dim] = k;
  const auto after = sums.narrow(dim, n - 1, 1).expand(shape);
  const auto table = torch::cat({before, sums, after}, dim);  // n + 2k + 1 along dim
  return (table.narrow(dim, 2 * k + 1, n) - table.narrow(dim, 0, n)) / static_cast<double>(2 * k + 1);
}

torch::Tensor gaussian_like(const torch::Tensor& x, int64_t k_rows, int64_t k_cols) {
  auto y = x;
  for (int pass = 0; pass < 3; ++pass) y = box_mean(y, k_rows, 2);
  for (int pass = 0; pass < 3; ++pass) y = box_mean(y, k_cols, 3);
  return y;
}

// The weight the three-pass kernel of radius k gives its own centre (one axis): the middle
// coefficient of the cube of the box polynomial, in closed form.
double centre_weight(int64_t k) {
  const double w = static_cast<double>(2 * k + 1);
  // Coefficient of the centre in (1 + z + ... + z^(2k))^3: sum over a + b + c = 3k, 0 <= a,b,c <= 2k.
  double count = 0.0;
  for (int64_t a = 0; a <= 2 * k; ++a) {
    const int64_t rest = 3 * k - a;  // b + c, each in [0, 2k]
    const int64_t lo = std::max<int64_t>(0, rest - 2 * k), hi = std::min<int64_t>(2 * k, rest);
    if (hi >= lo) count += static_cast<double>(hi - lo + 1);
  }
  return count / (w * w * w);
}

struct Weighted {
  torch::Tensor num;  // [1,H,W] float32: sum over scales of weight * blur(residual * mask)
  torch::Tensor den;  // [1,H,W] float32: the same of the mask
  double centre = 0;  // the weight a sample gives its own pixel in den
};

// Coarse scales run on a grid pooled by about a third of their sigma (they are smooth by
// construction) and come back bilinearly: the cost stays that of the finest scale.
Weighted accumulate(const torch::Tensor& residual_mm, const torch::Tensor& mask, double sigma_px,
                    const SampleCorrectionOptions& o) {
  const auto m = mask.to(residual_mm.device(), torch::kFloat);
  const int64_t height = m.size(1), width = m.size(2);
  const auto both = torch::stack({residual_mm.to(torch::kFloat) * m, m}).view({2, 1, height, width});
  auto sum = torch::zeros_like(both);
  double centre = 0.0, weight = 1.0, sigma = sigma_px;
  for (int64_t s = 0; s < o.scales; ++s, weight *= o.coarse_weight, sigma *= 4.0) {
    const int64_t pool = std::max<int64_t>(1, static_cast<int64_t>(std::floor(sigma / 3.0)));
    auto level = pool > 1 ? torch::avg_pool2d(both, {pool, pool}, {pool, pool}, {0, 0}, /*ceil_mode=*/true) : both;
    // A window wider than the grid sees the same pixels as one as wide as the grid.
    const int64_t k_rows = std::min(box_radius(sigma / pool), level.size(2));
    const int64_t k_cols = std::min(box_radius(sigma / pool), level.size(3));
    level = gaussian_like(level, k_rows, k_cols);
    if (pool > 1) {
      level = torch::upsample_bilinear2d(level, {height, width}, /*align_corners=*/false);
    }
    sum += weight * level;
    centre += weight * centre_weight(k_rows) * centre_weight(k_cols) / static_cast<double>(pool * pool);
  }
  return {sum[0], sum[1], centre};
}

torch::Tensor ratio(const Weighted& w) {
  // Far from every sample the weights underflow: no correction there.
  return torch::where(w.den > kNoWeight, w.num / w.den.clamp_min(kNoWeight), torch::zeros_like(w.num));
}

}  // namespace

const char* to_string(ResidualInterpolation v) { return v == ResidualInterpolation::kLinear ? "linear" : "gaussian"; }

ResidualInterpolation parse_residual_interpolation(const std::string& name) {
  if (name == "gaussian") return ResidualInterpolation::kGaussian;
  if (name == "linear") return ResidualInterpolation::kLinear;
  throw io::ConfigError("pipeline option 'sample_correction.interpolation' must be gaussian or linear, got '" + name +
                        "'");
}

void SampleCorrectionOptions::validate() const {
  auto fail = [](const std::string& what) { throw io::ConfigError("pipeline option 'sample_correction." + what); };
  if (!(spacing_factor > 0.0) || !std::isfinite(spacing_factor)) fail("spacing_factor' must be > 0");
  if (!(min_sigma_px > 0.0) || !std::isfinite(min_sigma_px)) fail("min_sigma_px' must be > 0");
  if (scales < 1 || scales > 6) fail("scales' must be in [1, 6]");
  if (!(coarse_weight > 0.0 && coarse_weight <= 1.0)) fail("coarse_weight' must be in (0, 1]");
  if (!(outlier_mm > 0.0) || !(outlier_relative >= 0.0) || !(outlier_spread >= 0.0)) {
    fail("outlier_mm' must be > 0, outlier_relative and outlier_spread >= 0");
  }
}

torch::Tensor interpolate_residuals(const torch::Tensor& residual_mm, const torch::Tensor& sample_mask,
                                    double sigma_px, const SampleCorrectionOptions& options) {
  TORCH_CHECK(residual_mm.dim() == 3 && residual_mm.size(0) == 1 && sample_mask.sizes() == residual_mm.sizes(),
              "interpolate_residuals: residual and mask must be [1,H,W] alike");
  return ratio(accumulate(residual_mm, sample_mask, sigma_px, options));
}

CorrectedDepth correct_with_samples(const torch::Tensor& depth_mm, const torch::Tensor& valid,
                                   const torch::Tensor& sparse_mm, const SampleCorrectionOptions& o,
                                   double network_pixel_px, const data::SampleTriangulation* triangulation) {
  TORCH_CHECK(depth_mm.dim() == 3 && depth_mm.size(0) == 1, "correct_with_samples: depth must be [1,H,W], got ",
              depth_mm.sizes());
  TORCH_CHECK(valid.sizes() == depth_mm.sizes() && sparse_mm.sizes() == depth_mm.sizes(),
              "correct_with_samples: depth, valid and sparse must have one shape");
  const auto depth = depth_mm.to(torch::kFloat);
  const auto sparse = sparse_mm.to(depth.device(), torch::kFloat);
  const auto inside = valid.to(depth.device(), torch::kBool);
  const auto measured = (sparse > kValidDepthThresholdMm) & inside;  // [1,H,W]
  const auto samples = measured.sum().item<int64_t>();
  if (samples == 0) return {depth, measured};
  const auto pixels = inside.sum().item<int64_t>();
  const double sigma = std::max(o.min_sigma_px, o.spacing_factor * std::sqrt(static_cast<double>(pixels) / samples));

  // The network writes each sample into its own pixel, so the residual there says nothing about
  // its error around it. Measure it against the network's depth on the ring of pixels without a
  // sample round each one instead (wider than a network pixel, whose value an upsampling spreads).
  const auto sample_free = (inside & measured.logical_not()).to(torch::kFloat).view({1, 1, depth.size(1), depth.size(2)});
  const int64_t ring = std::max<int64_t>(1, std::llround(kRingNetworkPixels * std::max(1.0, network_pixel_px)));
  auto around = torch::cat({depth.view_as(sample_free) * sample_free, sample_free});  // [2,1,H,W]
  around = box_mean(box_mean(around, ring, 2), ring, 3);
  const auto free_share = around[1][0];  // [H,W], share of the window without a sample
  const auto ring_depth = (around[0][0] / free_share.clamp_min(kNoWeight)).unsqueeze(0);
  // Where most neighbours are samples too, the network has seen them all and its depth at the
  // sample is its estimate there: the ring's weight falls from 1 to 0 as the free share drops
  // from kRingTrustedShare to kRingIgnoredShare.
  const auto ring_weight =
      ((free_share - kRingIgnoredShare) / (kRingTrustedShare - kRingIgnoredShare)).clamp(0.0, 1.0).unsqueeze(0);
  const auto reference = ring_weight * ring_depth + (1.0 - ring_weight) * depth;  // [1,H,W]
  const auto residual = torch::where(measured, sparse - reference, torch::zeros_like(depth));  // [1,H,W]
  const auto first = accumulate(residual, measured, sigma, o);
  // Leave-one-out: what the other samples predict at each sample's pixel. Judged only where the
  // others weigh at least as much as the sample itself (an isolated sample has no witnesses).
  const auto m = measured.to(torch::kFloat);
  const auto others_den = first.den - first.centre * m;
  const auto others = (first.num - first.centre * residual * m) / others_den.clamp_min(kNoWeight);
  const auto judged = measured & (others_den >= first.centre);
  const auto disagreement = (residual - others).abs();
  // Where the network itself is rough, neighbouring residuals differ anyway: a sample is an outlier
  // only beyond outlier_spread times the frame's median disagreement too.
  double spread = 0.0;
  if (judged.any().item<bool>()) spread = disagreement.masked_select(judged).median().item<double>();
  const auto bound = torch::clamp_min(o.outlier_relative * sparse, std::max(o.outlier_mm, o.outlier_spread * spread));
  const auto outlier = judged & (disagreement > bound);
  const auto used = measured & outlier.logical_not();

  // Without outliers the first pass is the answer; with them, interpolate again without them.
  auto correction =
      outlier.any().item<bool>() ? interpolate_residuals(residual, used, sigma, o) : ratio(first);  // [1,H,W]
  if (o.interpolation == ResidualInterpolation::kLinear) {
    // Inside the samples' triangles their barycentric blend, with each outlier's corner at what
    // its neighbours predict there (the triangulation stays that of every measured pixel).
    const auto corners = torch::where(outlier, others, residual);
    const auto linear = triangulation ? triangulation->interpolate(corners)
                                      : data::SampleTriangulation(measured).interpolate(corners);
    correction = torch::where(linear.covered.to(correction.device()), linear.value.to(correction.device()), correction);
  }
  auto corrected = torch::where(inside, depth + correction, depth);
  if (o.keep_samples) corrected = torch::where(used, sparse, corrected);
  return {corrected, used};
}

}  // namespace endoddc::pipeline
