#include "endoddc/pipeline/fine_detail.h"

#include <cmath>
#include <string>

#include "endoddc/data/triangulated_fill.h"
#include "endoddc/io/config_error.h"

namespace endoddc::pipeline {
namespace {

// The blend's steepness: a triangle half the crossover size gets w = 0.94, twice it 0.06.
constexpr double kBlendPower = 4.0;

void require_positive(const char* field, double value) {
  if (!(value > 0.0 && std::isfinite(value))) {
    throw io::ConfigError(std::string("pipeline option 'fine_detail.") + field + "' must be positive, got " +
                          std::to_string(value));
  }
}

}  // namespace

void FineDetailOptions::validate() const {
  require_positive("scale", scale);
  require_positive("beyond_hull_scale", beyond_hull_scale);
}

torch::Tensor add_fine_detail(const torch::Tensor& depth_mm, const torch::Tensor& valid, const torch::Tensor& sparse_mm,
                              const data::SampleTriangulation& triangulation, double network_pixel_px,
                              const FineDetailOptions& options) {
  if (triangulation.samples().sum().item<int64_t>() < 3) return depth_mm;
  const auto linear = triangulation.interpolate(sparse_mm);
  const auto& size = options.beyond_hull ? linear.resolution_px : linear.edge_px;
  const auto& target = options.beyond_hull ? linear.extended : linear.value;
  const auto crossover_px = torch::full_like(size, options.scale * network_pixel_px)
                                .masked_fill_(linear.covered.logical_not(), options.beyond_hull_scale * network_pixel_px);
  const auto weight = 1.0 / (1.0 + (size / crossover_px).pow(kBlendPower));
  const auto depth = depth_mm.to(torch::kCPU, torch::kFloat);
  const auto blended = depth + weight * (target - depth);
  const auto region = options.beyond_hull ? valid.to(torch::kCPU, torch::kBool)
                                          : linear.covered & valid.to(torch::kCPU, torch::kBool);
  return torch::where(region, blended, depth).to(depth_mm.device());
}

}  // namespace endoddc::pipeline
