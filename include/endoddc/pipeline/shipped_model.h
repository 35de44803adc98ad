// The default model: trained by config/train/shipped.yaml on randomized synthetic colon scenes,
// stored in the repository as models/endoddc_cpu.safetensors and linked into the pipeline library,
// so every user of CompletionPipeline (the nodelet, the evaluators, the bench, the demo) completes
// depth with trained weights without a path to find at run time.
#pragma once

#include <cstddef>
#include <cstdint>

#include "endoddc/model/model_weights.h"

namespace endoddc::pipeline {

/// The name results and reports give the shipped model.
inline constexpr const char* kShippedModelName = "endoddc_cpu (shipped)";

/// The safetensors image of models/endoddc_cpu.safetensors as linked into the library.
struct EmbeddedBytes {
  const uint8_t* data = nullptr;
  size_t size = 0;
};
EmbeddedBytes shipped_model_bytes();

/// Builds and loads the shipped model (eval mode, CPU, float32). Throws io::TensorFileError or
/// io::WeightsError if the embedded file is unusable (a build with a broken models/ file).
model::LoadedModel load_shipped_model();

}  // namespace endoddc::pipeline
