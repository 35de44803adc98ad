#include "endoddc/train/deployed_depth.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "endoddc/common/depth_constants.h"
#include "endoddc/data/baselines.h"
#include "endoddc/data/triangulated_fill.h"
#include "endoddc/train/depth_losses.h"

namespace endoddc::train {

torch::Tensor deployed_depth(const torch::Tensor& depth_mm, const torch::Tensor& sparse_mm,
                             const pipeline::SampleCorrectionOptions& correction,
                             const pipeline::FineDetailOptions& fine_detail) {
  TORCH_CHECK(depth_mm.dim() == 4 && depth_mm.size(1) == 1, "deployed_depth: depth must be [B,1,H,W], got ",
              depth_mm.sizes());
  TORCH_CHECK(sparse_mm.sizes() == depth_mm.sizes(), "deployed_depth: sparse depth ", sparse_mm.sizes(),
              " does not match the depth ", depth_mm.sizes());
  std::vector<torch::Tensor> frames;
  frames.reserve(static_cast<size_t>(depth_mm.size(0)));
  for (int64_t b = 0; b < depth_mm.size(0); ++b) {
    auto depth = depth_mm[b].to(torch::kCPU, torch::kFloat);  // [1,H,W]
    const auto sparse = sparse_mm[b].detach().to(torch::kCPU, torch::kFloat);
    const auto valid = torch::ones_like(sparse, torch::kBool);
    // One triangulation for both steps, of the measured pixels, as in CompletionPipeline.
    const data::SampleTriangulation triangulation(sparse > kValidDepthThresholdMm);
    // One network pixel is one pixel here: the network's grid is the frame's.
    constexpr double kNetworkPixelPx = 1.0;
    if (correction.enabled) {
      depth = pipeline::correct_with_samples(depth, valid, sparse, correction, kNetworkPixelPx, &triangulation).depth_mm;
    }
    if (fine_detail.enabled) {
      depth = pipeline::add_fine_detail(depth, valid, sparse, triangulation, kNetworkPixelPx, fine_detail);
    }
    frames.push_back(depth);
  }
  return torch::stack(frames);
}

torch::Tensor deployed_depth_loss(const torch::Tensor& depth_mm, const torch::Tensor& sparse_mm,
                                  const torch::Tensor& gt_mm, double max_depth_mm, double relative_floor_mm) {
  TORCH_CHECK(std::isfinite(relative_floor_mm) && relative_floor_mm >= 0.0,
              "deployed_depth_loss: relative_floor_mm must be >= 0, got ", relative_floor_mm);
  const auto deployed = deployed_depth(depth_mm, sparse_mm).to(gt_mm.device(), gt_mm.scalar_type());
  // One prediction: the sequence weighting (gamma) does not enter.
  if (relative_floor_mm == 0.0) {
    return seq_l1_loss({deployed}, gt_mm, max_depth_mm, /*gamma=*/1.0) + seq_l2_loss({deployed}, gt_mm, max_depth_mm, 1.0);
  }
  torch::Tensor loss = torch::zeros({}, gt_mm.options());
  for (int64_t b = 0; b < depth_mm.size(0); ++b) {
    const auto gt = gt_mm.narrow(0, b, 1);
    const std::vector<torch::Tensor> frame{deployed.narrow(0, b, 1)};
    // The baseline is a constant of the frame: only the network's depth is differentiated.
    const std::vector<torch::Tensor> baseline{
        data::nearest_fill(sparse_mm[b].detach()).unsqueeze(0).to(gt_mm.device(), gt_mm.scalar_type())};
    const double l1_scale = std::max(seq_l1_loss(baseline, gt, max_depth_mm, 1.0).item<double>(), relative_floor_mm);
    const double l2_scale = std::max(seq_l2_loss(baseline, gt, max_depth_mm, 1.0).item<double>(),
                                     relative_floor_mm * relative_floor_mm);
    loss = loss + seq_l1_loss(frame, gt, max_depth_mm, 1.0) / l1_scale + seq_l2_loss(frame, gt, max_depth_mm, 1.0) / l2_scale;
  }
  return loss;
}

}  // namespace endoddc::train
