#include "endoddc/data/sample_processing.h"

namespace endoddc::data {

DepthSample SampleProcessing::apply(DepthSample raw, uint64_t index, uint64_t epoch) const {
  Rng rng(mix_seed(mix_seed(seed, epoch), index));
  DepthSample s = transform ? transform->apply(raw, rng) : std::move(raw);
  if (sparse && sensor_range) {
    auto sensor = draw_sensor(*sensor_range, s.gt_depth_mm.size(1), s.gt_depth_mm.size(2), rng);
    sensor.mask_out_rate = sparse->mask_out_rate;
    s.sparse_depth_mm = simulate_sparse_depth(s, sensor, rng);
  } else {
    s.sparse_depth_mm = sparse ? simulate_sparse_depth(s, *sparse, rng) : torch::zeros_like(s.gt_depth_mm);
  }
  check_sample(s);
  return s;
}

}  // namespace endoddc::data
