// The logic of endoddc_convert: checkpoint -> safetensors conversion and tensor-file inspection.
// The executable (src/tools/convert) only parses the command line into a ConvertRequest.
#pragma once

#include <functional>
#include <ostream>
#include <stdexcept>
#include <string>
#include <vector>

#include "endoddc/io/safetensors.h"

namespace endoddc::tools {

/// Metadata key naming the file a converted weights file came from (its file name).
constexpr const char* kSourceMetadataKey = "source";

/// Thrown for an inconsistent request, an unusable option file or weight files that do not match.
class ConvertError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// What endoddc_convert was asked to do. Exactly one mode: convert (input + output, optionally
/// metadata_json), inspect, or list the parameters of a model configuration.
struct ConvertRequest {
  std::string input;          ///< --input: a torch.save checkpoint (or a safetensors file)
  std::string output;         ///< --output: the safetensors file to write
  std::string metadata_json;  ///< --metadata-json: a JSON object (the ModelOptions) stored as "model_options"
  /// --model-options: a preset name or model YAML file, resolved and validated as ModelOptions and
  /// stored as "model_options" (every field); excludes metadata_json
  std::string model_options_of;
  /// --average: more weight files of the same network; the output is the element-wise mean of
  /// `input` and these (a uniform weight average of fine-tunes from one start, README "Training")
  std::vector<std::string> average;
  std::string inspect;        ///< --inspect: a safetensors file (or torch.save checkpoint) to describe
  std::string list_parameters_of;  ///< --list-parameters --preset: a preset name or model YAML file
};

/// The --list-parameters text for a preset name or model YAML file: one `name<TAB>[d0, d1, ...]`
/// line per parameter and buffer, in reference state_dict order.
std::string list_model_parameters(const std::string& preset_or_path);

/// Reads a tensor file by content: a zip archive or a legacy pickle stream as a torch.save checkpoint
/// (import_torch_checkpoint), anything else as safetensors. Throws TensorFileError.
io::TensorFile read_tensor_file(const std::string& path);

/// Converts request.input to the safetensors file request.output: the tensors in checkpoint order,
/// the input's metadata (if safetensors) plus "source" = the input's file name and, when metadata_json
/// is set, "model_options" = that file's JSON object (compact); when model_options_of is set, the
/// ModelOptions it resolves to, as the trainer stores them. With `average`, every floating-point
/// tensor is the mean of the input's and the average files' (computed in double, stored in the
/// input's dtype); the others (e.g. BatchNorm's step counters) are the input's. Every file must
/// hold the same tensor names with the same shapes and dtypes. Returns a one-line summary.
/// Throws TensorFileError (unreadable input, failed write), ConvertError (bad options file, both
/// option sources) or std::invalid_argument / io::ConfigError (a bad preset or model YAML).
std::string convert_checkpoint(const ConvertRequest& request);

/// The --inspect text: the file, its tensor count and bytes, the metadata (one `key: value` line each,
/// sorted), then one `name<TAB>dtype<TAB>[shape]` line per tensor in file order.
std::string describe_tensor_file(const io::TensorFile& file);

/// Checks that `request` names exactly one mode and runs it (convert: summary to `out`; inspect:
/// describe_tensor_file to `out`; list: list_model_parameters to `out`). Returns the exit status: 0 ok, 1 failure (message on `err`).
int run_convert(const ConvertRequest& request, std::ostream& out, std::ostream& err);

}  // namespace endoddc::tools
