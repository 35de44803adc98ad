// A fuzz input read as a stream of values. Past its end every read yields zero, so a short input
// is still a complete one: the decoders choose their "consistent" variants on a zero byte, and an
// all-zero input decodes to well-formed messages (the seeds are a kind byte and zeros).
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

namespace endoddc_fuzz {

class FuzzedBytes {
 public:
  FuzzedBytes(const uint8_t* data, size_t size) : data_(data), size_(size) {}

  uint8_t byte() { return position_ < size_ ? data_[position_++] : 0; }

  uint32_t u32() {
    uint32_t value = 0;
    for (int i = 0; i < 4; ++i) value |= static_cast<uint32_t>(byte()) << (8 * i);
    return value;
  }

  uint64_t u64() {
    // Two statements: the order of the reads must not depend on the compiler.
    const uint64_t low = u32();
    const uint64_t high = u32();
    return low | (high << 32);
  }

  /// Any bit pattern: NaN payloads, infinities and subnormals included.
  double f64_bits() {
    const uint64_t bits = u64();
    double value;
    std::memcpy(&value, &bits, sizeof value);
    return value;
  }

  /// A length byte (at most max_length) and that many bytes, NUL and non-UTF-8 bytes included.
  std::string text(size_t max_length) {
    const size_t length = std::min<size_t>(byte(), max_length);
    std::string out(length, '\0');
    for (auto& c : out) c = static_cast<char>(byte());
    return out;
  }

  /// The next bytes into `out` (zeros past the end of the input).
  void fill(std::vector<uint8_t>& out) {
    const size_t taken = std::min(out.size(), remaining());
    std::copy_n(data_ + position_, taken, out.begin());
    std::fill(out.begin() + static_cast<std::ptrdiff_t>(taken), out.end(), uint8_t{0});
    position_ += taken;
  }

  size_t remaining() const { return size_ - position_; }

 private:
  const uint8_t* data_;
  size_t size_;
  size_t position_ = 0;
};

}  // namespace endoddc_fuzz
