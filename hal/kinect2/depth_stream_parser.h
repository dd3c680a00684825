#pragma once
// Reassembles the depth/IR stream of isochronous 0x84 into raw frames of 10
// sub-images (docs/spec/kinect2-usb.md §4.1-4.3), with the improvements the spec suggests:
//  - packets are found at i * packet_stride in a transfer, whatever the
//    actual lengths before them;
//  - a zero-length packet resynchronises (clears the sub-image being built);
//    a failed packet clears it too and skips data until the next boundary
//    (a zero-length packet or the short last packet of a sub-image);
//  - a sub-image is complete when its data plus this packet reach 298 496 +
//    152 bytes; its footer's magics (0, 9), length and subsequence are checked;
//  - a frame is emitted as soon as subsequence 9 completes the mask of all
//    ten, with the sequence and timestamp of its own footers; a frame with a
//    sub-image missing is dropped and counted, and never spoils the next one.
//
// Threads: one caller (the transport's event thread).

#include <cstdint>
#include <functional>
#include <span>
#include <vector>

#include "hal/kinect2/usb_transport.h"
#include "pipeline/kinect2/raw_depth_layout.h"

namespace lenslet::hal::kinect2 {

// Layout of the raw stream (pipeline/kinect2/raw_depth_layout.h).
constexpr size_t kSubImageDataBytes = lenslet::kinect2::kSubImageBytes;
constexpr size_t kSubImageFooterBytes = lenslet::kinect2::kDepthFooterBytes;
constexpr size_t kSubImagesInFrame = lenslet::kinect2::kSubImagesPerFrame;
constexpr size_t kRawFrameBytes = lenslet::kinect2::kRawDepthFrameBytes;
constexpr size_t kDepthPacketBytes = 33'792;      // a full iso packet (48 rows)
constexpr size_t kDepthLastPacketBytes = 28'312;  // 40 rows + footer
constexpr int kDepthPacketsPerSubImage = 9;
constexpr uint32_t kAllSubImages = (1u << kSubImagesInFrame) - 1;

struct DepthSubImageFooter {
  uint32_t magic0 = 0;
  uint32_t magic1 = 9;
  uint32_t timestamp = 0;  // 0.125 ms ticks
  uint32_t sequence = 0;
  uint32_t subsequence = 0;
  uint32_t length = kSubImageDataBytes;
};

std::vector<uint8_t> encodeDepthFooter(const DepthSubImageFooter& footer);
DepthSubImageFooter parseDepthFooter(std::span<const uint8_t> bytes);

struct RawDepthFrame {
  std::span<const uint8_t> data;  // kRawFrameBytes, valid during the callback only
  uint32_t sequence = 0;
  uint32_t timestamp = 0;  // footer of subsequence 9
};

struct DepthStreamStats {
  uint64_t frames = 0;
  uint64_t incomplete_frames = 0;  // dropped: a sub-image missing
  uint64_t bad_subimages = 0;      // footer magics, length or subsequence wrong
  uint64_t lost_packets = 0;       // packets with a failed status
  uint64_t oversize = 0;           // data beyond one sub-image without a footer
};

class DepthStreamParser {
 public:
  using FrameHandler = std::function<void(const RawDepthFrame&)>;
  explicit DepthStreamParser(FrameHandler handler);

  void addTransfer(const CompletedTransfer& transfer);
  void addPacket(std::span<const uint8_t> data, TransferStatus status);

  const DepthStreamStats& stats() const { return stats_; }

 private:
  void finishSubImage(std::span<const uint8_t> footer_bytes);

  FrameHandler handler_;
  std::vector<uint8_t> work_;
  std::vector<uint8_t> frame_;
  bool skipping_ = false;
  bool have_sequence_ = false;
  uint32_t sequence_ = 0;
  uint32_t mask_ = 0;
  DepthStreamStats stats_;
};

}  // namespace lenslet::hal::kinect2
