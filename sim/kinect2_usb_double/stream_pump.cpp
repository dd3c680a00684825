#include "sim/kinect2_usb_double/stream_pump.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "hal/kinect2/color_stream_parser.h"
#include "hal/kinect2/depth_stream_parser.h"

namespace lenslet::sim::kinect2_usb_double {

namespace k2 = hal::kinect2;
using hal::kinect2::TransferStatus;

namespace {

// Packs iso packets into transfers of the pool's size and delivers them.
class IsoPacker {
 public:
  IsoPacker(const StreamPool& pool, bool fail) : pool_(pool), fail_(fail) {
    buffer_.resize(static_cast<size_t>(pool.config.packets_per_transfer) *
                   pool.config.bytes_per_packet);
  }
  void add(std::span<const uint8_t> data, TransferStatus status) {
    const size_t offset = packets_.size() * pool_.config.bytes_per_packet;
    if (status == TransferStatus::Completed && !data.empty()) {
      std::memcpy(buffer_.data() + offset, data.data(), data.size());
    }
    packets_.push_back(k2::IsoPacketResult{
        status == TransferStatus::Completed ? static_cast<uint32_t>(data.size()) : 0u, status});
    if (packets_.size() == static_cast<size_t>(pool_.config.packets_per_transfer)) {
      flush();
    }
  }
  // Idle intervals: the rest of the transfer is zero-length packets.
  void finish() {
    while (!packets_.empty()) {
      add({}, TransferStatus::Completed);
    }
  }

 private:
  void flush() {
    k2::CompletedTransfer t;
    t.endpoint = pool_.config.endpoint;
    t.status = fail_ ? TransferStatus::Error : TransferStatus::Completed;
    t.data = buffer_;
    t.packet_stride = pool_.config.bytes_per_packet;
    t.packets = packets_;
    pool_.callback(t);
    packets_.clear();
  }
  const StreamPool& pool_;
  const bool fail_;
  std::vector<uint8_t> buffer_;
  std::vector<k2::IsoPacketResult> packets_;
};

}  // namespace

void pumpFrame(uint32_t frame, const StreamContent& c, const FrameFaults& faults,
               const StreamPool* color, const StreamPool* depth) {
  // 266/267 ticks of 0.125 ms per frame at 30 Hz.
  const uint32_t timestamp = 1000 + static_cast<uint32_t>(std::lround(frame * 266.667));
  if (color && !c.jpeg.empty()) {
    std::vector<uint8_t> message = k2::encodeColorFrame(c.jpeg, frame, timestamp);
    if (faults.corrupt_color_footer) {
      message[message.size() - k2::kColorFooterBytes] ^= 0xFF;
    }
    const size_t chunk = color->config.bytes_per_transfer;
    for (size_t offset = 0; offset < message.size(); offset += chunk) {
      size_t length = std::min(chunk, message.size() - offset);
      if (faults.short_color_transfer && offset == 0) {
        length /= 2;
      }
      k2::CompletedTransfer t;
      t.endpoint = k2::kColorEndpoint;
      t.data = std::span<const uint8_t>(message).subspan(offset, length);
      color->callback(t);
    }
  }
  if (depth && c.raw_depth.size() == k2::kRawFrameBytes) {
    const std::vector<int>& dropped = faults.dropped_iso_packets;
    IsoPacker packer(*depth, faults.fail_depth_transfers);
    for (size_t sub = 0; sub < k2::kSubImagesInFrame; ++sub) {
      const std::span<const uint8_t> image =
          c.raw_depth.subspan(sub * k2::kSubImageDataBytes, k2::kSubImageDataBytes);
      std::vector<uint8_t> last(image.begin() + 8 * k2::kDepthPacketBytes, image.end());
      k2::DepthSubImageFooter footer;
      footer.timestamp = timestamp;
      footer.sequence = frame;
      footer.subsequence = static_cast<uint32_t>(sub);
      const std::vector<uint8_t> footer_bytes = k2::encodeDepthFooter(footer);
      last.insert(last.end(), footer_bytes.begin(), footer_bytes.end());
      for (int p = 0; p < k2::kDepthPacketsPerSubImage; ++p) {
        const int index = static_cast<int>(sub) * k2::kDepthPacketsPerSubImage + p;
        const bool lost = std::find(dropped.begin(), dropped.end(), index) != dropped.end();
        const std::span<const uint8_t> data =
            p < 8 ? image.subspan(static_cast<size_t>(p) * k2::kDepthPacketBytes,
                                  k2::kDepthPacketBytes)
                  : std::span<const uint8_t>(last);
        packer.add(data, lost ? TransferStatus::Error : TransferStatus::Completed);
      }
      for (int z = 0; z < c.zero_packets_between; ++z) {
        packer.add({}, TransferStatus::Completed);
      }
    }
    packer.finish();
  }
}

}  // namespace lenslet::sim::kinect2_usb_double
