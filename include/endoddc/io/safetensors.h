// Reading and writing safetensors files: the weights and golden-tensor format of endoddc.
//
// Layout: 8-byte little-endian header length N, N bytes of UTF-8 JSON
// `{"name": {"dtype": "F32", "shape": [..], "data_offsets": [begin, end]}, ..., "__metadata__": {...}}`,
// then the raw little-endian tensor data; offsets are relative to the end of the header and the data
// regions tile the data buffer exactly (no gap, no overlap, no trailing bytes).
// Supported dtypes: F32, F64, F16, BF16, I64, I32, I16, I8, U8, BOOL.
#pragma once

#include <cstddef>
#include <cstdint>
#include <map>
#include <stdexcept>
#include <string>
#include <unordered_map>
#include <utility>
#include <vector>

#include <torch/torch.h>

namespace endoddc::io {

/// Thrown for unreadable, truncated, corrupt or inconsistent tensor files; what() names the file and the problem.
class TensorFileError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// The content of a safetensors file: tensors in header order, plus the string metadata.
struct TensorFile {
  std::vector<std::string> names;                          // header order
  std::unordered_map<std::string, torch::Tensor> tensors;  // CPU, contiguous, owning their memory
  std::map<std::string, std::string> metadata;             // "__metadata__" (string values)
  /// True when a tensor of that name is in the file.
  bool contains(const std::string& name) const;
  /// The tensor of that name; throws TensorFileError naming the key and the source when absent.
  const torch::Tensor& at(const std::string& name) const;
  std::string source;  // path or label, for messages
};

/// The largest JSON header accepted (bytes); larger headers are treated as corrupt.
constexpr uint64_t kMaxSafetensorsHeaderBytes = 100'000'000;
/// The largest tensor rank accepted.
constexpr size_t kMaxSafetensorsRank = 64;

/// Reads a whole safetensors file. Throws TensorFileError (naming `path`) when the file cannot be read
/// or fails any check of the format.
TensorFile read_safetensors(const std::string& path);

/// Parses a safetensors image held in memory (`data` may be null when `size` is 0). `source` names
/// the buffer in messages and in TensorFile::source. Throws TensorFileError on any format violation.
TensorFile parse_safetensors(const uint8_t* data, size_t size, const std::string& source);

/// Writes atomically (temp file in the same folder + rename). Tensors are made contiguous CPU copies.
/// Names must be unique, non-empty and not "__metadata__"; tensors must be defined and of a supported
/// dtype. Metadata is omitted from the header when empty. Throws TensorFileError (naming `path`) on
/// invalid input or an I/O failure; the destination is then left untouched.
void write_safetensors(const std::string& path, const std::vector<std::pair<std::string, torch::Tensor>>& tensors,
                       const std::map<std::string, std::string>& metadata = {});

/// The bytes write_safetensors would write, in memory (for small files, tests and round trips).
/// `source` names the caller in messages. Throws TensorFileError like write_safetensors.
std::vector<uint8_t> encode_safetensors(const std::vector<std::pair<std::string, torch::Tensor>>& tensors,
                                        const std::map<std::string, std::string>& metadata = {},
                                        const std::string& source = "<memory>");

/// The safetensors dtype string of a torch dtype ("F32", ...); throws TensorFileError for an
/// unsupported dtype.
std::string safetensors_dtype_name(torch::Dtype dtype);

}  // namespace endoddc::io
