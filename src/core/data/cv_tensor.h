// Zero-copy OpenCV views of CPU tensors (private to endoddc_core_data).
#pragma once

#include <opencv2/core.hpp>
#include <torch/torch.h>

namespace endoddc::data {

/// Plane c of a contiguous CPU float32 [C,H,W] tensor, as an H x W CV_32F matrix sharing memory.
inline cv::Mat float_plane(const torch::Tensor& t, int64_t c) {
  TORCH_CHECK(t.is_contiguous() && t.scalar_type() == torch::kFloat32 && t.dim() == 3,
              "float_plane: need a contiguous float32 [C,H,W] tensor");
  const int64_t h = t.size(1), w = t.size(2);
  return cv::Mat(static_cast<int>(h), static_cast<int>(w), CV_32F, t.data_ptr<float>() + c * h * w);
}

/// out[c] = f(in[c]) for every plane, out sized [C, height, width].
template <typename F>
torch::Tensor map_planes(const torch::Tensor& in, int64_t height, int64_t width, F f) {
  const auto src = in.contiguous();
  auto out = torch::zeros({src.size(0), height, width}, src.options());
  for (int64_t c = 0; c < src.size(0); ++c) {
    cv::Mat dst = float_plane(out, c);
    f(float_plane(src, c), dst);
  }
  return out;
}

}  // namespace endoddc::data
