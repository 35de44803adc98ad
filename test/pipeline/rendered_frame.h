// A rendered synthetic colon frame as CompletionInput, for the pipeline's tests (header-only).
#pragma once

#include <cstdint>

#include "endoddc/data/random.h"
#include "endoddc/data/sparse_sampling.h"
#include "endoddc/synthetic/synthetic_colon.h"
#include "endoddc/pipeline/completion_pipeline.h"

namespace endoddc::pipeline {

struct RenderedFrame {
  CompletionInput input;
  torch::Tensor gt_mm;  // [H,W]
};

/// The default scene of `seed` at pose 2, with `points` uniform sparse samples drawn with `seed`.
inline RenderedFrame render_frame(int64_t height, int64_t width, int64_t points, uint64_t seed) {
  synthetic::ColonRenderOptions render;
  render.height = height;
  render.width = width;
  const synthetic::SyntheticColon colon(synthetic::ColonSceneOptions{}, seed);
  const auto rendered = colon.render(colon.path_pose(synthetic::CameraPathOptions{}, 2), render);
  const auto sample = synthetic::to_depth_sample(rendered, "test");
  data::Rng rng(seed);
  RenderedFrame frame;
  frame.input.image = torch::from_blob(const_cast<uint8_t*>(rendered.rgb.data()), {height, width, 3}, torch::kUInt8).clone();
  frame.input.K = rendered.K;
  frame.input.sparse_depth_mm = data::sample_uniform(sample.gt_depth_mm, points, rng)[0];
  frame.gt_mm = sample.gt_depth_mm[0];
  return frame;
}

}  // namespace endoddc::pipeline
