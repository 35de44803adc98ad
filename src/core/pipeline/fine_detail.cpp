#include "endoddc/pipeline/fine_detail.h"

#include <algorithm>
#include <cmath>

#include "endoddc/common/depth_constants.h"
#include "endoddc/data/baselines.h"
#include "endoddc/io/config_error.h"

namespace endoddc::pipeline {

void FineDetailOptions::validate() const {
  if (!(scale > 0.0 && std::isfinite(scale))) {
    throw io::ConfigError("pipeline option 'fine_detail.scale' must be positive, got " + std::to_string(scale));
  }
}

torch::Tensor add_fine_detail(const torch::Tensor& depth_mm, const torch::Tensor& valid, const torch::Tensor& sparse_mm,
                              const torch::Tensor& network_sparse_mm, const FrameGeometry& geometry,
                              const FineDetailOptions& options) {
  const auto sparse = sparse_mm.to(torch::kCPU, torch::kFloat);
  if (!(sparse > kValidDepthThresholdMm).any().item<bool>()) return depth_mm;
  const auto camera_fill = data::nearest_fill_and_distance(sparse);  // one distance transform for both
  const auto network_fill = geometry.depth_to_input(data::nearest_fill(network_sparse_mm.to(torch::kCPU, torch::kFloat)));
  // A network pixel spans 1 / scale input pixels.
  const double network_pixel_px = 1.0 / std::min(geometry.scale_x(), geometry.scale_y());
  const double p = options.scale * network_pixel_px;
  const auto weight = torch::exp(-0.5 * (camera_fill.distance_px / p).square());
  const auto detail = (camera_fill.depth_mm - network_fill.depth_mm) * weight;
  return torch::where(valid & network_fill.valid, depth_mm + detail.to(depth_mm.device()), depth_mm);
}

}  // namespace endoddc::pipeline
