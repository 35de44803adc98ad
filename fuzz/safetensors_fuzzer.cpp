// libFuzzer target for the safetensors parser. A TensorFileError is the expected answer to bad input;
// any other exception, a sanitizer report, or an accepted file that does not round-trip is a finding.
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <unordered_set>

#include "endoddc/io/safetensors.h"

namespace {

[[noreturn]] void finding(const char* what) {
  std::fprintf(stderr, "safetensors_fuzzer: %s\n", what);
  std::abort();
}

bool same_bytes(const torch::Tensor& a, const torch::Tensor& b) {
  if (a.scalar_type() != b.scalar_type() || a.sizes() != b.sizes()) return false;
  const auto bytes = static_cast<size_t>(a.numel() * a.element_size());
  return bytes == 0 || std::memcmp(a.data_ptr(), b.data_ptr(), bytes) == 0;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using endoddc::io::TensorFile;
  TensorFile file;
  try {
    file = endoddc::io::parse_safetensors(data, size, "fuzz-input");
  } catch (const endoddc::io::TensorFileError&) {
    return 0;
  }

  // What the parser accepted must be self-consistent ...
  if (file.names.size() != file.tensors.size()) finding("names and tensors disagree");
  std::unordered_set<std::string> unique(file.names.begin(), file.names.end());
  if (unique.size() != file.names.size()) finding("duplicate names accepted");
  std::vector<std::pair<std::string, torch::Tensor>> tensors;
  for (const auto& name : file.names) {
    const torch::Tensor& tensor = file.at(name);
    if (!tensor.is_contiguous() || tensor.device().type() != torch::kCPU) finding("tensor not contiguous CPU");
    tensors.emplace_back(name, tensor);
  }
  // ... and survive an exact write/read round trip.
  const std::vector<uint8_t> encoded = endoddc::io::encode_safetensors(tensors, file.metadata, "fuzz-round-trip");
  const TensorFile again = endoddc::io::parse_safetensors(encoded.data(), encoded.size(), "fuzz-round-trip");
  if (again.names != file.names) finding("round trip changed the names");
  if (again.metadata != file.metadata) finding("round trip changed the metadata");
  for (const auto& name : file.names)
    if (!same_bytes(again.at(name), file.at(name))) finding("round trip changed a tensor");
  return 0;
}
