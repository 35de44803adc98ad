#include "endoddc/model/stage_observer.h"

namespace endoddc::model {

const char* stage_name(Stage stage) {
  switch (stage) {
    case Stage::kBackbone: return "backbone";
    case Stage::kGru: return "gru";
    case Stage::kDiffusion: return "diffusion";
    case Stage::kUpsample: return "upsample";
    case Stage::kSpn: return "spn";
  }
  return "unknown";
}

}  // namespace endoddc::model
