// Saving and loading a whole EndoDdc model: safetensors weights with the ModelOptions in metadata.
#pragma once

#include <string>

#include "endoddc/io/state_dict.h"
#include "endoddc/model/endoddc.h"

namespace endoddc::model {

/// Metadata key under which a weights file stores the model's ModelOptions as JSON.
inline constexpr const char* kModelOptionsMetadataKey = "model_options";

/// Writes the model's tensors (reference names) and its options as JSON (metadata key
/// kModelOptionsMetadataKey), atomically.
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
/// The same for a file already read (or parsed from memory, as the shipped model is).
LoadedModel load_model(const io::TensorFile& file, const ModelOptions* options_override = nullptr);

}  // namespace endoddc::model
