// Reading and writing ModelOptions: YAML files in config/model/ and the JSON kept in weight files.
//
// One schema for both through io/options_document.h (JSON is valid YAML): an optional `preset` names the starting point, every
// other key overrides one field. Unknown keys are errors, so a typo never passes silently.
#pragma once

#include <string>

#include "endoddc/io/config_error.h"
#include "endoddc/model/model_options.h"

namespace endoddc::model {

/// Unreadable files, malformed documents, unknown keys and invalid values: the one configuration
/// error of every options document.
using io::ConfigError;

/// Parses a YAML or JSON document; the result is validated. `source` names it in messages.
ModelOptions model_options_from_string(const std::string& document, const std::string& source = "<string>");
/// Reads a YAML file (e.g. config/model/small.yaml).
ModelOptions load_model_options(const std::string& path);
/// Resolves a preset name or a path to a YAML file.
ModelOptions resolve_model_options(const std::string& preset_or_path);
/// Every field as one JSON object (round-trips through model_options_from_string).
std::string model_options_to_json(const ModelOptions& options);

}  // namespace endoddc::model
