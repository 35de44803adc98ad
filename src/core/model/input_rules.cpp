#include "endoddc/model/input_rules.h"

namespace endoddc::model {

void check_network_inputs(const torch::Tensor& rgb, const torch::Tensor& sparse_depth_mm,
                          const torch::Tensor& parameter, const char* who) {
  TORCH_CHECK(rgb.defined() && sparse_depth_mm.defined(), who, ": undefined input");
  TORCH_CHECK(rgb.dim() == 4 && rgb.size(1) == 3, who, ": rgb must be [B,3,H,W], got ", rgb.sizes());
  TORCH_CHECK(sparse_depth_mm.dim() == 4 && sparse_depth_mm.size(1) == 1 && sparse_depth_mm.size(0) == rgb.size(0) &&
                  sparse_depth_mm.size(2) == rgb.size(2) && sparse_depth_mm.size(3) == rgb.size(3),
              who, ": sparse depth must be [B,1,H,W] matching rgb ", rgb.sizes(), ", got ", sparse_depth_mm.sizes());
  TORCH_CHECK(rgb.size(2) % kInputMultiple == 0 && rgb.size(3) % kInputMultiple == 0, who,
              ": H and W must be multiples of ", kInputMultiple, ", got ", rgb.size(2), "x", rgb.size(3));
  TORCH_CHECK(rgb.size(2) >= kMinInputSide && rgb.size(3) >= kMinInputSide, who, ": H and W must be at least ",
              kMinInputSide, ", got ", rgb.size(2), "x", rgb.size(3));
  TORCH_CHECK(rgb.is_floating_point() && sparse_depth_mm.is_floating_point(), who,
              ": rgb and sparse depth must be floating point, got ", rgb.scalar_type(), " and ",
              sparse_depth_mm.scalar_type());
  if (parameter.defined()) {
    TORCH_CHECK(rgb.device() == parameter.device() && sparse_depth_mm.device() == parameter.device(), who,
                ": inputs must be on the model's device ", parameter.device(), ", got ", rgb.device(), " and ",
                sparse_depth_mm.device());
    TORCH_CHECK(rgb.scalar_type() == parameter.scalar_type() && sparse_depth_mm.scalar_type() == parameter.scalar_type(),
                who, ": inputs must have the model's dtype ", parameter.scalar_type(), ", got ", rgb.scalar_type(),
                " and ", sparse_depth_mm.scalar_type());
  }
}

}  // namespace endoddc::model
