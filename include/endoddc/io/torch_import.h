// Import of PyTorch `torch.save` checkpoints (zip format, PyTorch >= 1.6) without Python.
#pragma once

#include <string>

#include "endoddc/io/safetensors.h"

namespace endoddc::io {

/// Reads a `torch.save` zip file with torch::pickle_load and returns its tensors:
/// - the file must hold a dict; when it has a key "net" (else "state_dict") whose value is a dict,
///   that inner dict is the state dict, otherwise the outer dict is;
/// - non-tensor entries of the outer dict (epoch, args, ...) are skipped; a non-tensor value inside a
///   "net"/"state_dict" dict is an error;
/// - a leading "module." (DataParallel) is stripped from every key;
/// - tensors come back as CPU, contiguous copies owning their memory, in the dict's order, with one
///   of the dtypes safetensors supports. `metadata` is empty, `source` is `path`.
/// Throws TensorFileError naming `path` when the file cannot be read, is not a torch.save zip archive
/// (for the legacy format it says how to re-save), is corrupt, holds no tensors, or holds Python objects
/// C++ cannot rebuild (an OrderedDict, an argparse Namespace, custom classes): then the message says
/// how to export a plain dict of tensors in Python and to store the arguments separately as JSON.
TensorFile import_torch_checkpoint(const std::string& path);

/// The Python lines that turn a checkpoint into a file import_torch_checkpoint reads (for messages).
std::string torch_export_hint();

}  // namespace endoddc::io
