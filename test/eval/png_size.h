// Width and height of a PNG file from its IHDR chunk, so tests can check written images without
// an image library.
#pragma once

#include <cstdint>
#include <fstream>
#include <optional>
#include <string>
#include <utility>

namespace endoddc::test {

/// {width, height}, or nullopt if `path` is not a PNG file.
inline std::optional<std::pair<uint32_t, uint32_t>> png_size(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  unsigned char header[24] = {};
  if (!in.read(reinterpret_cast<char*>(header), sizeof(header))) return std::nullopt;
  const unsigned char signature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  for (int i = 0; i < 8; ++i) {
    if (header[i] != signature[i]) return std::nullopt;
  }
  if (std::string(reinterpret_cast<char*>(header + 12), 4) != "IHDR") return std::nullopt;
  auto be32 = [&](int at) {
    return (uint32_t{header[at]} << 24) | (uint32_t{header[at + 1]} << 16) | (uint32_t{header[at + 2]} << 8) |
           uint32_t{header[at + 3]};
  };
  return std::make_pair(be32(16), be32(20));
}

}  // namespace endoddc::test
