#include "endoddc/train/depth_downsample.h"

#include "endoddc/common/depth_constants.h"

namespace endoddc::train {

namespace F = torch::nn::functional;

DownsampledDepth masked_mean_downsample(const torch::Tensor& depth, const torch::Tensor& valid,
                                        int64_t factor) {
  TORCH_CHECK(depth.defined() && valid.defined(), "masked_mean_downsample: undefined tensor");
  TORCH_CHECK(depth.dim() == 4, "masked_mean_downsample: depth must be [B,C,H,W], got ",
              depth.sizes());
  TORCH_CHECK(depth.is_floating_point(), "masked_mean_downsample: depth must be floating point");
  TORCH_CHECK(valid.sizes() == depth.sizes(), "masked_mean_downsample: valid ", valid.sizes(),
              " does not match depth ", depth.sizes());
  TORCH_CHECK(factor >= 1, "masked_mean_downsample: factor must be >= 1, got ", factor);
  TORCH_CHECK(depth.size(2) % factor == 0 && depth.size(3) % factor == 0,
              "masked_mean_downsample: H and W (", depth.size(2), "x", depth.size(3),
              ") must be multiples of ", factor);

  const auto valid_f = (valid != 0).to(depth.scalar_type());  // [B,C,H,W], 0/1
  const auto pool = F::AvgPool2dFuncOptions(factor).stride(factor);
  // Average of depth and of validity, then their ratio: the same arithmetic as the reference's
  // avg_pool(gt) / avg_pool(mask), so results agree to the last bit wherever invalid samples are
  // 0. The reference does not mask the depth before pooling; masking here only differs for GT
  // values in (0, kValidDepthThresholdMm], which shift a cell mean by less than 1e-4 mm.
  const auto depth_mean = F::avg_pool2d(depth * valid_f, pool);  // [B,C,H/r,W/r]
  const auto valid_mean = F::avg_pool2d(valid_f, pool);          // [B,C,H/r,W/r], k/r²
  const auto has_sample = valid_mean > 0;
  // The smallest non-zero pooled validity is 1/r²; clamping to it keeps the masked-out branch of
  // the division finite (so no NaN gradient leaks through where()) without changing valid cells.
  const double min_fraction = 1.0 / static_cast<double>(factor * factor);
  DownsampledDepth out;
  out.depth = torch::where(has_sample, depth_mean / valid_mean.clamp_min(min_fraction),
                           torch::zeros_like(depth_mean));
  out.valid = has_sample.to(depth.scalar_type());
  return out;
}

DownsampledDepth masked_mean_downsample(const torch::Tensor& depth_mm, int64_t factor) {
  TORCH_CHECK(depth_mm.defined(), "masked_mean_downsample: undefined tensor");
  return masked_mean_downsample(depth_mm, depth_mm.detach() > kValidDepthThresholdMm, factor);
}

}  // namespace endoddc::train
