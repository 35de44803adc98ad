#include "endoddc/eval/depth_metrics.h"

#include <cmath>

#include "endoddc/common/depth_constants.h"

namespace endoddc::eval {

namespace {

DepthMetrics from_array(const std::array<double, 11>& v) {
  DepthMetrics m;
  m.rmse = v[0];
  m.mae = v[1];
  m.irmse = v[2];
  m.imae = v[3];
  m.rel = v[4];
  m.delta_1_25 = v[5];
  m.delta_1_25_2 = v[6];
  m.delta_1_25_3 = v[7];
  m.delta_1_02 = v[8];
  m.delta_1_05 = v[9];
  m.delta_1_10 = v[10];
  return m;
}

double sum_as_double(const torch::Tensor& t) { return t.sum(torch::kFloat64).item<double>(); }

}  // namespace

std::array<double, 11> DepthMetrics::as_array() const {
  return {rmse,         mae,          irmse,      imae,       rel,       delta_1_25,
          delta_1_25_2, delta_1_25_3, delta_1_02, delta_1_05, delta_1_10};
}

const std::array<const char*, 11>& DepthMetrics::names() {
  static const std::array<const char*, 11> kNames{"RMSE",  "MAE",   "iRMSE",   "iMAE",
                                                  "REL",   "D1.25", "D1.25^2", "D1.25^3",
                                                  "D1.02", "D1.05", "D1.10"};
  return kNames;
}

DepthMetrics compute_depth_metrics(const torch::Tensor& pred_mm, const torch::Tensor& gt_mm) {
  TORCH_CHECK(pred_mm.defined() && gt_mm.defined(), "compute_depth_metrics: undefined tensor");
  TORCH_CHECK(pred_mm.sizes() == gt_mm.sizes(), "compute_depth_metrics: prediction ",
              pred_mm.sizes(), " and ground truth ", gt_mm.sizes(), " differ in shape");
  TORCH_CHECK(
      gt_mm.dim() >= 2 && gt_mm.dim() <= 4 && gt_mm.numel() == gt_mm.size(-1) * gt_mm.size(-2),
      "compute_depth_metrics: expected one image ([H,W], [1,H,W] or [1,1,H,W]), got ",
      gt_mm.sizes());
  TORCH_CHECK(pred_mm.is_floating_point() && gt_mm.is_floating_point(),
              "compute_depth_metrics: prediction and ground truth must be floating point");

  torch::NoGradGuard no_grad;
  const auto mask = gt_mm.detach() > kValidDepthThresholdMm;
  const auto pred = pred_mm.detach().masked_select(mask);  // [N]
  const auto gt = gt_mm.detach().masked_select(mask);      // [N]
  const auto n = static_cast<double>(gt.numel());
  if (gt.numel() == 0)
    throw NoValidDepthError("compute_depth_metrics: no valid ground-truth pixel");

  const auto diff = pred - gt;
  const auto abs_diff = diff.abs();
  // Every gt here is valid, so only the prediction's inverse needs the zeroing.
  const auto pred_inv = torch::where(pred > kValidDepthThresholdMm, 1.0 / (pred + kDepthEpsilon),
                                     torch::zeros_like(pred));
  const auto gt_inv = 1.0 / (gt + kDepthEpsilon);
  const auto diff_inv = pred_inv - gt_inv;
  const auto ratio = torch::maximum(gt / (pred + kDepthEpsilon), pred / (gt + kDepthEpsilon));

  std::array<double, 11> v{};
  v[0] = std::sqrt(sum_as_double(diff * diff) / n);
  v[1] = sum_as_double(abs_diff) / n;
  v[2] = std::sqrt(sum_as_double(diff_inv * diff_inv) / n);
  v[3] = sum_as_double(diff_inv.abs()) / n;
  v[4] = sum_as_double(abs_diff / (gt + kDepthEpsilon)) / n;
  const std::array<double, 6> taus{1.25, 1.25 * 1.25, 1.25 * 1.25 * 1.25, 1.02, 1.05, 1.10};
  for (size_t i = 0; i < taus.size(); ++i) v[5 + i] = sum_as_double(ratio < taus[i]) / n;
  return from_array(v);
}

void MetricsAccumulator::add(const DepthMetrics& metrics) {
  const auto v = metrics.as_array();
  for (size_t i = 0; i < v.size(); ++i) sum_[i] += v[i];
  ++count_;
}

DepthMetrics MetricsAccumulator::mean() const {
  if (count_ == 0) throw NoValidDepthError("MetricsAccumulator::mean: no image was added");
  std::array<double, 11> v{};
  for (size_t i = 0; i < v.size(); ++i) v[i] = sum_[i] / static_cast<double>(count_);
  return from_array(v);
}

}  // namespace endoddc::eval
