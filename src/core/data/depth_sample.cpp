#include "endoddc/data/depth_sample.h"

namespace endoddc::data {

void check_sample(const DepthSample& s) {
  TORCH_CHECK(s.rgb.defined() && s.rgb.dim() == 3 && s.rgb.size(0) == 3,
              "DepthSample ", s.id, ": rgb must be [3,H,W]");
  TORCH_CHECK(s.rgb.scalar_type() == torch::kFloat32, "DepthSample ", s.id, ": rgb must be float32");
  const auto h = s.rgb.size(1);
  const auto w = s.rgb.size(2);
  for (const auto* t : {&s.sparse_depth_mm, &s.gt_depth_mm}) {
    TORCH_CHECK(t->defined() && t->dim() == 3 && t->size(0) == 1 && t->size(1) == h &&
                    t->size(2) == w,
                "DepthSample ", s.id, ": depth maps must be [1,", h, ",", w, "]");
    TORCH_CHECK(t->scalar_type() == torch::kFloat32, "DepthSample ", s.id,
                ": depth maps must be float32");
  }
}

DepthBatch collate(const std::vector<DepthSample>& samples) {
  TORCH_CHECK(!samples.empty(), "collate: no samples");
  std::vector<torch::Tensor> rgb, sparse, gt, k;
  DepthBatch batch;
  for (const auto& s : samples) {
    check_sample(s);
    TORCH_CHECK(s.rgb.sizes() == samples.front().rgb.sizes(), "collate: sample ", s.id,
                " has size ", s.rgb.sizes(), ", the first has ", samples.front().rgb.sizes());
    rgb.push_back(s.rgb);
    sparse.push_back(s.sparse_depth_mm);
    gt.push_back(s.gt_depth_mm);
    const auto a = s.K.as_array();
    k.push_back(torch::tensor(std::vector<float>(a.begin(), a.end())));
    batch.ids.push_back(s.id);
  }
  batch.rgb = torch::stack(rgb);
  batch.sparse_depth_mm = torch::stack(sparse);
  batch.gt_depth_mm = torch::stack(gt);
  batch.intrinsics = torch::stack(k);
  return batch;
}

torch::Tensor imagenet_normalize(const torch::Tensor& rgb) {
  TORCH_CHECK((rgb.dim() == 3 && rgb.size(0) == 3) || (rgb.dim() == 4 && rgb.size(1) == 3),
              "imagenet_normalize: rgb must be [3,H,W] or [B,3,H,W], got ", rgb.sizes());
  TORCH_CHECK(rgb.is_floating_point(), "imagenet_normalize: rgb must be floating point");
  const std::vector<int64_t> shape = rgb.dim() == 3 ? std::vector<int64_t>{3, 1, 1}
                                                    : std::vector<int64_t>{1, 3, 1, 1};
  const auto mean = torch::tensor({0.485, 0.456, 0.406}, rgb.options()).view(shape);
  const auto stddev = torch::tensor({0.229, 0.224, 0.225}, rgb.options()).view(shape);
  return (rgb - mean) / stddev;
}

}  // namespace endoddc::data
