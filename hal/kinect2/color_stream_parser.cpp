#include "hal/kinect2/color_stream_parser.h"

#include <utility>

#include "pipeline/kinect2/byte_io.h"

namespace lenslet::hal::kinect2 {

using namespace lenslet::kinect2::byte_io;

std::vector<uint8_t> encodeColorFrame(std::span<const uint8_t> jpeg, uint32_t sequence,
                                      uint32_t timestamp, uint32_t filler) {
  std::vector<uint8_t> bytes;
  appendU32(bytes, sequence);
  appendU32(bytes, kColorHeaderMagic);
  bytes.insert(bytes.end(), jpeg.begin(), jpeg.end());
  while (bytes.size() % 4 != 0) {
    bytes.push_back(0xA5);
  }
  bytes.insert(bytes.end(), filler, 0x5A);
  const size_t footer = bytes.size();
  bytes.resize(footer + kColorFooterBytes, 0);
  const std::span<uint8_t> f(bytes.data() + footer, kColorFooterBytes);
  writeU32(f, 0, kColorFooterMagicHeader);
  writeU32(f, 4, sequence);
  writeU32(f, 8, filler);
  writeU32(f, 20, timestamp);
  writeF32(f, 24, 10.0f);
  writeF32(f, 28, 1.0f);
  writeU32(f, 32, kColorFooterMagicFooter);
  writeU32(f, 36, static_cast<uint32_t>(bytes.size()));
  writeF32(f, 40, 2.2f);
  return bytes;
}

ColorStreamParser::ColorStreamParser(size_t transfer_bytes, FrameHandler handler)
    : transfer_bytes_(transfer_bytes), handler_(std::move(handler)) {
  buffer_.reserve(kColorMaxFrameBytes);
}

void ColorStreamParser::addTransfer(std::span<const uint8_t> data) {
  if (buffer_.size() + data.size() > kColorMaxFrameBytes) {
    ++stats_.corrupt_footers;
    buffer_.clear();
    return;
  }
  buffer_.insert(buffer_.end(), data.begin(), data.end());
  if (tryFooter()) {
    buffer_.clear();
    return;
  }
  // A short transfer ends a frame; without a footer the frame is lost.
  if (data.size() < transfer_bytes_) {
    ++stats_.corrupt_footers;
    buffer_.clear();
  }
}

bool ColorStreamParser::tryFooter() {
  const size_t length = buffer_.size();
  if (length <= kColorHeaderBytes + kColorFooterBytes) {
    return false;
  }
  const std::span<const uint8_t> all(buffer_);
  const std::span<const uint8_t> f = all.subspan(length - kColorFooterBytes);
  if (readU32(f, 0) != kColorFooterMagicHeader || readU32(f, 32) != kColorFooterMagicFooter) {
    return false;
  }
  ColorFrameFooter footer;
  footer.sequence = readU32(f, 4);
  footer.filler_length = readU32(f, 8);
  footer.timestamp = readU32(f, 20);
  footer.exposure = readF32(f, 24);
  footer.gain = readF32(f, 28);
  footer.packet_size = readU32(f, 36);
  footer.gamma = readF32(f, 40);
  if (length < footer.packet_size) {
    ++stats_.short_frames;
    return true;
  }
  if (length != footer.packet_size || readU32(all, 0) != footer.sequence ||
      readU32(all, 4) != kColorHeaderMagic ||
      length - kColorHeaderBytes - kColorFooterBytes < footer.filler_length) {
    ++stats_.corrupt_footers;
    return true;
  }
  // n = bytes after the header up to the filler; EOI ends at n, n-1, n-2 or n-3.
  const size_t n = length - kColorHeaderBytes - kColorFooterBytes - footer.filler_length;
  const std::span<const uint8_t> body = all.subspan(kColorHeaderBytes, n);
  size_t jpeg_length = 0;
  for (size_t back = 0; back < 4 && back + 2 <= n; ++back) {
    const size_t end = n - back;
    if (body[end - 2] == 0xFF && body[end - 1] == 0xD9) {
      jpeg_length = end;  // keep the smallest end position that matches
    }
  }
  if (jpeg_length == 0 || body[0] != 0xFF || body[1] != 0xD8) {
    ++stats_.corrupt_footers;
    return true;
  }
  ++stats_.frames;
  handler_(ColorJpegFrame{body.first(jpeg_length), footer});
  return true;
}

}  // namespace lenslet::hal::kinect2
