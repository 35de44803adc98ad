#include "endoddc/data/relighting.h"

namespace endoddc::data {

Relighting draw_relighting(Rng& rng) {
  Relighting light;
  light.exposure = rng.log_uniform(0.5, 2.0);
  light.gamma = rng.log_uniform(0.7, 1.4);
  for (auto& c : light.channel) c = rng.uniform(0.85, 1.15);
  light.tilt_x = rng.uniform(-0.5, 0.5);
  light.tilt_y = rng.uniform(-0.5, 0.5);
  light.curvature = rng.uniform(-0.5, 0.2);
  light.centre_x = rng.uniform(-0.7, 0.7);
  light.centre_y = rng.uniform(-0.7, 0.7);
  return light;
}

torch::Tensor relight(const torch::Tensor& rgb, const Relighting& light) {
  TORCH_CHECK(rgb.dim() == 3 && rgb.size(0) == 3, "relight: rgb must be [3,H,W]");
  const auto opts = rgb.options().dtype(torch::kFloat);
  const int64_t h = rgb.size(1), w = rgb.size(2);
  const auto y = torch::linspace(-1.0, 1.0, h, opts).view({h, 1});
  const auto x = torch::linspace(-1.0, 1.0, w, opts).view({1, w});
  const auto r2 = (x - light.centre_x).square() + (y - light.centre_y).square();  // [h,w]
  const auto field = torch::exp(light.tilt_x * x + light.tilt_y * y + light.curvature * r2);
  const auto channel = torch::tensor({light.channel[0], light.channel[1], light.channel[2]}, opts).view({3, 1, 1});
  return (rgb.to(torch::kFloat).clamp(0.0, 1.0).pow(light.gamma) * field * channel * light.exposure)
      .clamp(0.0, 1.0)
      .contiguous();
}

}  // namespace endoddc::data
