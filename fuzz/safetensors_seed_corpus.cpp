// Writes a small seed corpus for safetensors_fuzzer: each golden file with its tensors cut to a few
// elements (names, dtypes, ranks and metadata kept), plus files covering every dtype, a scalar, an
// empty tensor and no tensors. Usage: safetensors_seed_corpus GOLDEN_DIR OUT_DIR
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>

#include "endoddc/io/safetensors.h"

namespace {

namespace fs = std::filesystem;
using NamedTensors = std::vector<std::pair<std::string, torch::Tensor>>;

// At most 2 entries along each dimension keeps the file small and the structure intact.
torch::Tensor shrink(const torch::Tensor& tensor) {
  torch::Tensor small = tensor;
  for (int64_t d = 0; d < small.dim(); ++d) small = small.narrow(d, 0, std::min<int64_t>(small.size(d), 2));
  return small.contiguous();
}

void write(const fs::path& path, const NamedTensors& tensors, const std::map<std::string, std::string>& metadata) {
  const std::vector<uint8_t> bytes = endoddc::io::encode_safetensors(tensors, metadata, path.string());
  std::ofstream(path, std::ios::binary).write(reinterpret_cast<const char*>(bytes.data()),
                                             static_cast<std::streamsize>(bytes.size()));
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 3) {
    std::cerr << "usage: " << argv[0] << " GOLDEN_DIR OUT_DIR\n";
    return 2;
  }
  const fs::path golden = argv[1];
  const fs::path out = argv[2];
  fs::create_directories(out);
  int written = 0;
  try {
    for (const auto& entry : fs::directory_iterator(golden)) {
      if (entry.path().extension() != ".safetensors") continue;
      const auto file = endoddc::io::read_safetensors(entry.path().string());
      NamedTensors tensors;
      for (const auto& name : file.names) tensors.emplace_back(name, shrink(file.at(name)));
      write(out / entry.path().filename(), tensors, file.metadata);
      ++written;
    }
    torch::manual_seed(0);
    write(out / "all_dtypes.safetensors",
          {{"f32", torch::randn({2})},
           {"f64", torch::randn({1}, torch::kFloat64)},
           {"f16", torch::randn({2}).to(torch::kFloat16)},
           {"bf16", torch::randn({1, 2}).to(torch::kBFloat16)},
           {"i64", torch::tensor({int64_t{-3}})},
           {"i32", torch::tensor({1, 2}, torch::kInt32)},
           {"i16", torch::tensor({7}, torch::kInt16)},
           {"i8", torch::tensor({-1}, torch::kInt8)},
           {"u8", torch::tensor({255}, torch::kUInt8)},
           {"bool", torch::tensor({true, false})},
           {"scalar", torch::tensor(1.0)},
           {"empty", torch::zeros({0, 3})}},
          {{"model_options", R"({"preset":"tiny"})"}, {"source", "seed"}});
    write(out / "no_tensors.safetensors", {}, {});
    written += 2;
  } catch (const std::exception& error) {
    std::cerr << "safetensors_seed_corpus: " << error.what() << "\n";
    return 1;
  }
  std::cout << "wrote " << written << " seed files to " << out.string() << "\n";
  return 0;
}
