// The network's optional classical pre-fill (ModelOptions::prefill).
//
// With a pre-fill the backbone's depth stem sees a dense classical completion of the sparse map
// (nearest fill or IP-Basic, data/baselines.h; linear over the samples' triangles,
// data/triangulated_fill.h) instead of the sparse map itself, so every pixel of
// the encoder's depth input carries a measured-depth estimate however few the samples are. The
// sparse map still reaches DySPN, which anchors the output on the measurements.
#pragma once

#include <torch/torch.h>

#include "endoddc/model/model_options.h"

namespace endoddc::model {

/// sparse depth [B,1,H,W] mm (0 = missing) -> the depth stem's input, same shape, device and
/// dtype: the sparse map itself for kNone, else each image's fill (computed on the CPU; an image
/// without samples stays all zero). Never part of an autograd graph: the fill is a constant input.
torch::Tensor prefill_depth(const torch::Tensor& sparse_depth_mm, PrefillSource source);

}  // namespace endoddc::model
