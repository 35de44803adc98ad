// Channels-last (NHWC) memory format for chosen stages of the network.
//
// cuDNN's tensor-core convolutions work on NHWC; with NCHW tensors every convolution under
// reduced precision pays for transposes around it. Whether NHWC wins depends on the stage (the
// PVT backbone is as much attention and LayerNorm as convolution, the UNet and the GRUs are mostly
// convolutions), so it is chosen per stage and measured (endoddc_bench --channels-last, README
// "Performance"). Converting a stage's 4-D weights is enough: a convolution with an NHWC weight
// returns NHWC, and the activations of the stage follow.
#pragma once

#include <string>
#include <vector>

#include "endoddc/model/endoddc.h"

namespace endoddc::pipeline {

/// Throws io::ConfigError for a stage name other than "backbone", "gru", "diffusion" and "spn", or a
/// repeated one.
void check_channels_last_stages(const std::vector<std::string>& stages);

/// Puts the 4-D weights of those stages' modules in channels-last format, in place (values and
/// names unchanged). Throws io::ConfigError for a bad stage list.
void apply_channels_last(model::EndoDdc& model, const std::vector<std::string>& stages);

}  // namespace endoddc::pipeline
