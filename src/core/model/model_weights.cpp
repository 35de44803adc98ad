#include "endoddc/model/model_weights.h"

#include "endoddc/model/model_options_io.h"

namespace endoddc::model {

void save_model(const std::string& path, EndoDdc& model) {
  io::save_weights(path, *model, {{kModelOptionsMetadataKey, model_options_to_json(model->options())}});
}

ModelOptions read_model_options(const io::TensorFile& file) {
  const auto it = file.metadata.find(kModelOptionsMetadataKey);
  if (it == file.metadata.end()) {
    throw ConfigError(file.source + ": holds no model options (metadata '" +
                      std::string(kModelOptionsMetadataKey) + "'); pass the model configuration explicitly");
  }
  return model_options_from_string(it->second, file.source + " metadata");
}

LoadedModel load_model(const std::string& path, const ModelOptions* options_override) {
  return load_model(io::read_safetensors(path), options_override);
}

LoadedModel load_model(const io::TensorFile& file, const ModelOptions* options_override) {
  const ModelOptions options = options_override ? *options_override : read_model_options(file);
  LoadedModel loaded;
  loaded.model = EndoDdc(options);
  loaded.report = io::load_state_dict(*loaded.model, file, /*strict=*/true);
  loaded.model->eval();
  return loaded;
}

}  // namespace endoddc::model
