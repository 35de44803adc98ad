// Module weights by name: the PyTorch state_dict order, loading with a report, saving to safetensors.
#pragma once

#include <cstdint>
#include <map>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <torch/torch.h>

#include "endoddc/io/safetensors.h"

namespace endoddc::io {

/// Thrown by a strict load_state_dict whose file does not match the module; what() is the summary.
class WeightsError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Parameters and buffers in PyTorch state_dict order: modules in pre-order (`named_modules()`), for
/// each module its own parameters, then its own buffers; names joined with ".". Undefined tensors
/// (PyTorch's None) are left out. The tensors are the module's own (not copies).
std::vector<std::pair<std::string, torch::Tensor>> ordered_state_dict(const torch::nn::Module& module);

/// What load_state_dict found, by name.
struct LoadReport {
  std::vector<std::string> missing;     ///< in the module, not in the file (module order)
  std::vector<std::string> unexpected;  ///< in the file, not in the module (file order)
  struct Mismatch {
    std::string name;
    std::vector<int64_t> expected, found;  ///< module shape, file shape
  };
  std::vector<Mismatch> mismatched;  ///< same name, different shape (never copied)
  size_t loaded = 0;                 ///< tensors copied into the module
  /// True when every module tensor had a same-shaped counterpart and the file had nothing else.
  bool ok() const;
  /// One line: counts, then the names (the first few of each kind) with shapes for mismatches.
  std::string summary() const;
};

/// Copies the file's tensors into the module's parameters and buffers of the same name, converting
/// dtype and device to the module tensor's (no autograd history). A tensor whose shape differs is
/// never copied. When `strict` and the report is not ok, throws WeightsError (what() = source + summary)
/// before copying anything, so the module is unchanged; otherwise copies what matches and returns the report.
LoadReport load_state_dict(torch::nn::Module& module, const TensorFile& file, bool strict = true);

/// Writes ordered_state_dict(module) to a safetensors file (atomically, see write_safetensors).
void save_weights(const std::string& path, const torch::nn::Module& module,
                  const std::map<std::string, std::string>& metadata);

/// One line per tensor, `name<TAB>[d0, d1, ...]` (scalars `[]`), each ending in '\n': the format of
/// the first two columns of the reference state_dict list.
std::string format_parameter_list(const std::vector<std::pair<std::string, torch::Tensor>>& tensors);

}  // namespace endoddc::io
