#include "endoddc/io/torch_import.h"

#include <cstring>
#include <fstream>
#include <iterator>
#include <set>
#include <vector>

#include <torch/serialize.h>

namespace endoddc::io {
namespace {

constexpr const char* kDataParallelPrefix = "module.";
// Keys under which training scripts nest the state dict, in order of preference.
const std::vector<std::string> kNestedStateDictKeys = {"net", "state_dict"};
constexpr char kZipMagic[] = {'P', 'K', '\x03', '\x04'};
constexpr unsigned char kPickleProtocolOpcode = 0x80;

[[noreturn]] void fail(const std::string& path, const std::string& problem) {
  throw TensorFileError(path + ": " + problem);
}

std::string first_line(const std::string& text) {
  const auto newline = text.find('\n');
  return newline == std::string::npos ? text : text.substr(0, newline);
}

std::vector<char> read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) fail(path, std::string("cannot open: ") + std::strerror(errno));
  std::vector<char> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) fail(path, "read failed");
  return bytes;
}

torch::Tensor owned_tensor(const std::string& path, const std::string& key, const torch::Tensor& tensor) {
  if (tensor.layout() != torch::kStrided || tensor.is_quantized())
    fail(path, "tensor '" + key + "' is sparse or quantized; only dense tensors can be converted");
  try {
    safetensors_dtype_name(tensor.scalar_type());
  } catch (const TensorFileError& error) {
    fail(path, "tensor '" + key + "': " + error.what());
  }
  // Checkpoint tensors often share storages (views, tied weights); each copy owns its memory.
  return tensor.detach().to(torch::kCPU).clone(torch::MemoryFormat::Contiguous);
}

}  // namespace

std::string torch_export_hint() {
  return "To convert such a checkpoint, export a plain dict of tensors in Python:\n"
         "    import torch, json\n"
         "    ckpt = torch.load('ckpt.pt', map_location='cpu')\n"
         "    torch.save({k: v for k, v in ckpt['net'].items()}, 'weights.pt')\n"
         "and store the training arguments separately as JSON, e.g.\n"
         "    json.dump(vars(ckpt['args']), open('args.json', 'w'), indent=2)";
}

TensorFile import_torch_checkpoint(const std::string& path) {
  const std::vector<char> bytes = read_file(path);
  if (bytes.size() < sizeof(kZipMagic) || std::memcmp(bytes.data(), kZipMagic, sizeof(kZipMagic)) != 0) {
    if (!bytes.empty() && static_cast<unsigned char>(bytes[0]) == kPickleProtocolOpcode)
      fail(path, "this is the legacy (pre-zip) torch.save format; re-save it with PyTorch >= 1.6:\n"
                 "    torch.save(torch.load('old.pt', map_location='cpu'), 'new.pt')");
    fail(path, "not a torch.save checkpoint (no zip archive signature)");
  }

  torch::IValue content;
  try {
    content = torch::pickle_load(bytes);
  } catch (const c10::Error& error) {
    const std::string reason = first_line(error.what_without_backtrace());
    // Failures of the zip layer mean a damaged file; anything else is content the unpickler rejects.
    if (reason.find("PytorchStreamReader") != std::string::npos)
      fail(path, "corrupt or truncated torch.save archive (" + reason + ")");
    fail(path, "cannot unpickle the checkpoint (" + reason +
                   "). It probably holds Python objects that C++ cannot rebuild (an OrderedDict state_dict, an "
                   "argparse Namespace, custom classes).\n" + torch_export_hint());
  } catch (const std::exception& error) {
    fail(path, "cannot read the checkpoint (" + first_line(error.what()) + ")\n" + torch_export_hint());
  }

  if (!content.isGenericDict())
    fail(path, "the checkpoint holds a value of type " + content.tagKind() + ", not a dict of tensors\n" + torch_export_hint());
  c10::Dict<torch::IValue, torch::IValue> state = content.toGenericDict();
  bool nested = false;
  for (const auto& key : kNestedStateDictKeys) {
    const auto it = state.find(torch::IValue(key));
    if (it == state.end()) continue;
    if (!it->value().isGenericDict())
      fail(path, "the checkpoint's '" + key + "' entry is of type " + it->value().tagKind() + ", not a dict of tensors\n" +
                     torch_export_hint());
    state = it->value().toGenericDict();
    nested = true;
    break;
  }

  TensorFile file;
  file.source = path;
  for (const auto& entry : state) {
    if (!entry.key().isString()) {
      if (!nested) continue;
      fail(path, "the state dict has a key of type " + entry.key().tagKind() + "; expected parameter names");
    }
    std::string name = entry.key().toStringRef();
    if (!entry.value().isTensor()) {
      if (!nested) continue;
      fail(path, "state dict entry '" + name + "' is of type " + entry.value().tagKind() + ", not a tensor");
    }
    if (name.rfind(kDataParallelPrefix, 0) == 0) name.erase(0, std::strlen(kDataParallelPrefix));
    if (name.empty()) fail(path, "the state dict has an empty parameter name");
    if (file.tensors.count(name) != 0)
      fail(path, "parameter '" + name + "' appears twice (with and without the 'module.' prefix)");
    file.tensors.emplace(name, owned_tensor(path, name, entry.value().toTensor()));
    file.names.push_back(std::move(name));
  }
  if (file.names.empty()) fail(path, "the checkpoint holds no tensors\n" + torch_export_hint());
  return file;
}

}  // namespace endoddc::io
