#include "convert/convert_tool.h"

#include <cerrno>
#include <cstring>
#include <fstream>
#include <iterator>
#include <sstream>

#include <nlohmann/json.hpp>

#include "common/tool_main.h"
#include "endoddc/io/shape_format.h"
#include "endoddc/io/state_dict.h"
#include "endoddc/io/torch_import.h"
#include "endoddc/model/endoddc.h"
#include "endoddc/model/model_options_io.h"
#include "endoddc/model/model_weights.h"

namespace endoddc::tools {

using namespace io;
using model::kModelOptionsMetadataKey;
namespace {

constexpr const char* kProgram = "endoddc_convert";

// torch.save writes a zip archive (PyTorch >= 1.6) or, in the legacy format, a bare pickle stream
// (first byte: the PROTO opcode); safetensors starts with a small little-endian length instead.
bool looks_like_torch_save(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  char magic[4] = {};
  in.read(magic, sizeof(magic));
  const bool zip = in.gcount() == 4 && std::memcmp(magic, "PK\x03\x04", 4) == 0;
  const bool legacy_pickle = in.gcount() >= 1 && static_cast<unsigned char>(magic[0]) == 0x80;
  return zip || legacy_pickle;
}

std::string file_name(const std::string& path) {
  const auto slash = path.find_last_of('/');
  return slash == std::string::npos ? path : path.substr(slash + 1);
}

std::string read_model_options_json(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ConvertError(path + ": cannot open the metadata JSON: " + std::strerror(errno));
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  nlohmann::ordered_json options;
  try {
    options = nlohmann::ordered_json::parse(text);
  } catch (const nlohmann::json::exception& error) {
    throw ConvertError(path + ": the metadata JSON does not parse: " + error.what());
  }
  if (!options.is_object())
    throw ConvertError(path + ": the metadata JSON must be an object (the model options), not " +
                       std::string(options.type_name()));
  return options.dump();
}

int64_t byte_count(const TensorFile& file) {
  int64_t bytes = 0;
  for (const auto& name : file.names) bytes += file.at(name).numel() * file.at(name).element_size();
  return bytes;
}

// The element-wise mean of `tensors` (the first file's) and the same tensors of `others`.
void average_into(std::vector<std::pair<std::string, torch::Tensor>>& tensors, const std::vector<std::string>& others) {
  std::vector<TensorFile> files;
  for (const auto& path : others) files.push_back(read_tensor_file(path));
  for (auto& [name, tensor] : tensors) {
    std::vector<torch::Tensor> same;
    for (size_t i = 0; i < files.size(); ++i) {
      if (!files[i].contains(name)) throw ConvertError(others[i] + ": has no tensor " + name + " to average");
      const torch::Tensor& other = files[i].at(name);
      if (other.sizes() != tensor.sizes() || other.scalar_type() != tensor.scalar_type())
        throw ConvertError(others[i] + ": " + name + " is " + safetensors_dtype_name(other.scalar_type()) + " " +
                           format_shape(other.sizes()) + ", the input's " + safetensors_dtype_name(tensor.scalar_type()) +
                           " " + format_shape(tensor.sizes()));
      same.push_back(other);
    }
    if (!tensor.is_floating_point()) continue;
    auto sum = tensor.to(torch::kDouble);
    for (const auto& other : same) sum = sum + other.to(torch::kDouble);
    tensor = (sum / static_cast<double>(same.size() + 1)).to(tensor.scalar_type());
  }
  for (size_t i = 0; i < files.size(); ++i) {
    if (files[i].names.size() != tensors.size())
      throw ConvertError(others[i] + ": holds " + std::to_string(files[i].names.size()) + " tensors, the input " +
                         std::to_string(tensors.size()));
  }
}

}  // namespace

TensorFile read_tensor_file(const std::string& path) {
  if (looks_like_torch_save(path)) return import_torch_checkpoint(path);
  return read_safetensors(path);
}

std::string convert_checkpoint(const ConvertRequest& request) {
  if (request.input.empty() || request.output.empty())
    throw ConvertError("converting needs both --input and --output");
  if (!request.metadata_json.empty() && !request.model_options_of.empty())
    throw ConvertError("--metadata-json and --model-options both set the model options; give one");
  // Read the options first: a bad options file should fail before the (large) checkpoint is read.
  std::string model_options, options_source = request.metadata_json;
  if (!request.metadata_json.empty()) model_options = read_model_options_json(request.metadata_json);
  if (!request.model_options_of.empty()) {
    model_options = model::model_options_to_json(model::resolve_model_options(request.model_options_of));
    options_source = request.model_options_of;
  }
  const TensorFile file = read_tensor_file(request.input);
  std::map<std::string, std::string> metadata = file.metadata;
  metadata[kSourceMetadataKey] = file_name(request.input);
  if (!model_options.empty()) metadata[kModelOptionsMetadataKey] = model_options;

  std::vector<std::pair<std::string, torch::Tensor>> tensors;
  tensors.reserve(file.names.size());
  for (const auto& name : file.names) tensors.emplace_back(name, file.at(name));
  if (!request.average.empty()) average_into(tensors, request.average);
  write_safetensors(request.output, tensors, metadata);
  return "wrote " + std::to_string(tensors.size()) + " tensors (" + std::to_string(byte_count(file)) +
         " bytes) from " + request.input +
         (request.average.empty() ? "" : " averaged with " + std::to_string(request.average.size()) + " more") +
         " to " + request.output +
         (model_options.empty() ? "" : " with model options from " + options_source);
}

std::string describe_tensor_file(const TensorFile& file) {
  std::ostringstream text;
  text << "file: " << file.source << "\n";
  text << "tensors: " << file.names.size() << " (" << byte_count(file) << " bytes)\n";
  text << "metadata: " << file.metadata.size() << (file.metadata.empty() ? "\n" : " entries\n");
  for (const auto& [key, value] : file.metadata) text << "  " << key << ": " << value << "\n";
  for (const auto& name : file.names) {
    const torch::Tensor& tensor = file.at(name);
    text << name << "\t" << safetensors_dtype_name(tensor.scalar_type()) << "\t" << format_shape(tensor.sizes()) << "\n";
  }
  return text.str();
}

std::string list_model_parameters(const std::string& preset_or_path) {
  model::EndoDdc model(model::resolve_model_options(preset_or_path));
  return format_parameter_list(ordered_state_dict(*model));
}

int run_convert(const ConvertRequest& request, std::ostream& out, std::ostream& err) {
  return run_tool(
      kProgram,
      [&] {
        const bool converting = !request.input.empty() || !request.output.empty() || !request.metadata_json.empty() ||
                                !request.model_options_of.empty() || !request.average.empty();
        const bool inspecting = !request.inspect.empty();
        const bool listing = !request.list_parameters_of.empty();
        if (int{converting} + int{inspecting} + int{listing} > 1) {
          throw ConvertError("modes cannot be combined: --input/--output, --inspect and --list-parameters are separate");
        }
        if (!converting && !inspecting && !listing) {
          throw ConvertError("nothing to do: give --input CKPT --output FILE, --inspect FILE or --list-parameters --preset NAME");
        }
        if (inspecting) {
          out << describe_tensor_file(read_tensor_file(request.inspect));
        } else if (listing) {
          out << list_model_parameters(request.list_parameters_of);
        } else {
          out << convert_checkpoint(request) << "\n";
        }
        return 0;
      },
      err);
}

}  // namespace endoddc::tools
