#pragma once
// Reassembles the colour stream of bulk 0x83 into JPEG frames (docs/spec/kinect2-usb.md §3).
// Transfers are appended to an assembly buffer; after each one the last 56
// bytes are tried as the frame footer. A frame is handed over only if its
// header and footer agree (magics, sequence, packet_size = assembled length)
// and the JPEG's EOI sits where the footer's filler length says.
//
// Rejections are counted, and the buffer starts afresh:
//  - short frame: a valid footer, but fewer bytes than packet_size arrived
//    (a transfer came short or got lost);
//  - corrupt footer: a short transfer (the end of a frame) without a valid
//    footer, a footer whose sequence or size disagree, a missing EOI, or a
//    frame longer than the 2 MiB buffer.
//
// Threads: one caller (the transport's event thread).

#include <cstdint>
#include <functional>
#include <span>
#include <vector>

namespace lenslet::hal::kinect2 {

constexpr uint32_t kColorHeaderMagic = 0x42424242;
constexpr uint32_t kColorFooterMagicHeader = 0x39393939;
constexpr uint32_t kColorFooterMagicFooter = 0x42424242;
constexpr size_t kColorHeaderBytes = 8;
constexpr size_t kColorFooterBytes = 56;
constexpr size_t kColorMaxFrameBytes = 2 * 1024 * 1024;

struct ColorFrameFooter {
  uint32_t sequence = 0;
  uint32_t filler_length = 0;
  uint32_t timestamp = 0;  // 0.125 ms ticks
  float exposure = 0;
  float gain = 0;
  uint32_t packet_size = 0;
  float gamma = 0;
};

struct ColorJpegFrame {
  std::span<const uint8_t> jpeg;  // valid during the callback only
  ColorFrameFooter footer;
};

struct ColorStreamStats {
  uint64_t frames = 0;
  uint64_t short_frames = 0;
  uint64_t corrupt_footers = 0;
};

// A whole frame message as the device sends it (header, JPEG, 0xA5 padding to
// 4 bytes, `filler` bytes of 'Z', footer); for the simulated device and tests.
std::vector<uint8_t> encodeColorFrame(std::span<const uint8_t> jpeg, uint32_t sequence,
                                      uint32_t timestamp, uint32_t filler = 16);

class ColorStreamParser {
 public:
  using FrameHandler = std::function<void(const ColorJpegFrame&)>;

  // `transfer_bytes`: the nominal transfer size; a shorter one ends a frame.
  ColorStreamParser(size_t transfer_bytes, FrameHandler handler);

  void addTransfer(std::span<const uint8_t> data);
  // Discards a partial frame (a failed transfer, a restart).
  void reset() { buffer_.clear(); }

  const ColorStreamStats& stats() const { return stats_; }

 private:
  bool tryFooter();  // true if the buffer was consumed (frame or rejection)

  size_t transfer_bytes_;
  FrameHandler handler_;
  std::vector<uint8_t> buffer_;
  ColorStreamStats stats_;
};

}  // namespace lenslet::hal::kinect2
