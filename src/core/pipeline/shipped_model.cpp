#include "endoddc/pipeline/shipped_model.h"

#include "endoddc/io/safetensors.h"

// Defined by the generated shipped_model.S (cmake/shipped_model.S.in).
extern "C" const uint8_t endoddc_shipped_model_begin[];
extern "C" const uint8_t endoddc_shipped_model_end[];

namespace endoddc::pipeline {

EmbeddedBytes shipped_model_bytes() {
  return {endoddc_shipped_model_begin,
          static_cast<size_t>(endoddc_shipped_model_end - endoddc_shipped_model_begin)};
}

model::LoadedModel load_shipped_model() {
  const auto bytes = shipped_model_bytes();
  return model::load_model(io::parse_safetensors(bytes.data, bytes.size, "models/endoddc_cpu.safetensors (embedded)"));
}

}  // namespace endoddc::pipeline
