// Saving and loading a whole EndoDdc model: safetensors weights with the ModelOptions in metadata.
#pragma once

#include <string>

#include "endoddc/io/state_dict.h"
#include "endoddc/model/endoddc.h"

namespace endoddc::model {

/// Writes the model's tensors (reference names) and its options as JSON (metadata key
/// io::kModelOptionsMetadataKey), atomically.
void save_model(const std::string& path, EndoDdc& model);

/// The ModelOptions stored in a weights file. Throws io::TensorFileError if the file is unreadable
/// and ConfigError if it holds no (or invalid) options.
ModelOptions read_model_options(const io::TensorFile& file);

struct LoadedModel {
  EndoDdc model{nullptr};
  io::LoadReport report;
};

/// Builds the model described by the file's metadata (or by `options_override` when the file holds
/// bare weights, e.g. converted from a PyTorch checkpoint) and loads its tensors by name.
/// Strict: any missing, unexpected or mis-shaped tensor throws io::WeightsError naming them.
LoadedModel load_model(const std::string& path, const ModelOptions* options_override = nullptr);

/// The `endoddc_convert --list-parameters` text for a preset name or model YAML file: one
/// `name<TAB>[d0, d1, ...]` line per parameter and buffer, in reference state_dict order.
std::string list_model_parameters(const std::string& preset_or_path);

}  // namespace endoddc::model
