#include "endoddc/model/model_weights.h"

#include "endoddc/model/model_options_io.h"

namespace endoddc::model {

void save_model(const std::string& path, EndoDdc& model) {
  io::save_weights(path, *model, {{io::kModelOptionsMetadataKey, model_options_to_json(model->options())}});
}

ModelOptions read_model_options(const io::TensorFile& file) {
  const auto it = file.metadata.find(io::kModelOptionsMetadataKey);
  if (it == file.metadata.end()) {
    throw ConfigError(file.source + ": holds no model options (metadata '" +
                      std::string(io::kModelOptionsMetadataKey) + "'); pass the model configuration explicitly");
  }
  return model_options_from_string(it->second, file.source + " metadata");
}

LoadedModel load_model(const std::string& path, const ModelOptions* options_override) {
  const auto file = io::read_safetensors(path);
  const ModelOptions options = options_override ? *options_override : read_model_options(file);
  LoadedModel loaded;
  loaded.model = EndoDdc(options);
  loaded.report = io::load_state_dict(*loaded.model, file, /*strict=*/true);
  loaded.model->eval();
  return loaded;
}

std::string list_model_parameters(const std::string& preset_or_path) {
  EndoDdc model(resolve_model_options(preset_or_path));
  return io::format_parameter_list(io::ordered_state_dict(*model));
}

}  // namespace endoddc::model
