#include "endoddc/data/sample_processing.h"

#include "endoddc/data/depth_warp.h"
#include "endoddc/data/relighting.h"

namespace endoddc::data {

namespace {
// Streams of their own, so switching the depth warp, the relighting or the dropout on leaves every
// other draw of the sample as it was.
constexpr uint64_t kRgbDropoutStream = 0x72676264726f70ULL;
constexpr uint64_t kRelightStream = 0x72656c69676874ULL;
constexpr uint64_t kDepthWarpStream = 0x64657074687770ULL;
}  // namespace

DepthSample SampleProcessing::apply(DepthSample raw, uint64_t index, uint64_t epoch) const {
  const uint64_t sample_seed = mix_seed(mix_seed(seed, epoch), index);
  Rng rng(sample_seed);
  DepthSample s = transform ? transform->apply(raw, rng) : std::move(raw);
  if (depth_warp > 0.0) {
    Rng warp_rng(mix_seed(sample_seed, kDepthWarpStream));
    if (warp_rng.bernoulli(depth_warp)) s.gt_depth_mm = warp_depth(s.gt_depth_mm, draw_depth_warp(warp_rng));
  }
  if (sparse && sensor_range) {
    auto sensor = draw_sensor(*sensor_range, s.gt_depth_mm.size(1), s.gt_depth_mm.size(2), rng);
    sensor.mask_out_rate = sparse->mask_out_rate;
    s.sparse_depth_mm = simulate_sparse_depth(s, sensor, rng);
  } else {
    s.sparse_depth_mm = sparse ? simulate_sparse_depth(s, *sparse, rng) : torch::zeros_like(s.gt_depth_mm);
  }
  if (relight > 0.0) {
    Rng light_rng(mix_seed(sample_seed, kRelightStream));
    if (light_rng.bernoulli(relight)) s.rgb = data::relight(s.rgb, draw_relighting(light_rng));
  }
  if (rgb_dropout > 0.0 && Rng(mix_seed(sample_seed, kRgbDropoutStream)).bernoulli(rgb_dropout))
    s.rgb = s.rgb.mean({1, 2}, /*keepdim=*/true).expand_as(s.rgb).contiguous();
  check_sample(s);
  return s;
}

}  // namespace endoddc::data
