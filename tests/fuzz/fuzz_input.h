#pragma once
// Reads a fuzzer's input as a script of choices and payloads, for targets
// whose input is more than one buffer (device replies, stream packets). An
// exhausted input reads as zeros.

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <span>

namespace lenslet::fuzz {

class FuzzInput {
 public:
  FuzzInput(const uint8_t* data, size_t size) : data_(data), size_(size) {}

  bool empty() const { return at_ >= size_; }
  size_t remaining() const { return size_ - at_; }

  uint8_t u8() { return empty() ? 0 : data_[at_++]; }
  uint16_t u16() { return static_cast<uint16_t>(u8() | u8() << 8); }
  uint32_t u32() { return static_cast<uint32_t>(u16()) | static_cast<uint32_t>(u16()) << 16; }

  // Up to `count` bytes (fewer at the end of the input).
  std::span<const uint8_t> bytes(size_t count) {
    const size_t n = std::min(count, remaining());
    const std::span<const uint8_t> out(data_ + at_, n);
    at_ += n;
    return out;
  }

  // Fills `out` from the input, zeros after its end.
  void fill(std::span<uint8_t> out) {
    const std::span<const uint8_t> in = bytes(out.size());
    std::copy(in.begin(), in.end(), out.begin());
    std::fill(out.begin() + static_cast<std::ptrdiff_t>(in.size()), out.end(), uint8_t{0});
  }

 private:
  const uint8_t* data_;
  size_t size_;
  size_t at_ = 0;
};

}  // namespace lenslet::fuzz
