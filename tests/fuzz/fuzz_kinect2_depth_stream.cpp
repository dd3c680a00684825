// Reassembly of the Kinect v2's depth stream (hal/kinect2/depth_stream_parser.h)
// from a script of packets: zero-length, failed, full, a sub-image's short
// last packet with a footer from the input, any length of input bytes, a
// whole sub-image, or an isochronous transfer of several packets. Every
// frame handed over must be a whole raw frame.
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <span>
#include <vector>

#include "hal/kinect2/depth_stream_parser.h"

#include "fuzz_input.h"

namespace {

namespace k2 = lenslet::hal::kinect2;

// A sub-image's last packet: its rows, then a footer from the input.
std::vector<uint8_t> lastPacket(lenslet::fuzz::FuzzInput& in) {
  k2::DepthSubImageFooter footer;
  const uint8_t flags = in.u8();
  footer.sequence = in.u8() % 4;
  footer.subsequence = in.u8() % 12;
  footer.timestamp = in.u32();
  if ((flags & 1) != 0) {
    footer.magic0 = in.u32();
  }
  if ((flags & 2) != 0) {
    footer.magic1 = in.u32();
  }
  if ((flags & 4) != 0) {
    footer.length = in.u32();
  }
  std::vector<uint8_t> packet(k2::kDepthLastPacketBytes - k2::kSubImageFooterBytes, flags);
  const std::vector<uint8_t> bytes = k2::encodeDepthFooter(footer);
  packet.insert(packet.end(), bytes.begin(), bytes.end());
  return packet;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  lenslet::fuzz::FuzzInput in(data, size);
  k2::DepthStreamParser parser([](const k2::RawDepthFrame& frame) {
    if (frame.data.size() != k2::kRawFrameBytes) {
      std::fprintf(stderr, "a raw depth frame of %zu bytes\n", frame.data.size());
      std::abort();
    }
    volatile uint8_t sink = frame.data.front() ^ frame.data.back();
    (void)sink;
  });
  const std::vector<uint8_t> full(k2::kDepthPacketBytes, 0x11);
  for (int step = 0; step < 64 && !in.empty(); ++step) {
    switch (in.u8() % 7) {
      case 0:
        parser.addPacket({}, k2::TransferStatus::Completed);
        break;
      case 1:
        parser.addPacket(full, static_cast<k2::TransferStatus>(1 + in.u8() % 5));
        break;
      case 2:
        parser.addPacket(full, k2::TransferStatus::Completed);
        break;
      case 3:
        parser.addPacket(lastPacket(in), k2::TransferStatus::Completed);
        break;
      case 4: {
        std::vector<uint8_t> packet(in.u16() % (k2::kDepthPacketBytes + 1));
        in.fill(packet);
        parser.addPacket(packet, k2::TransferStatus::Completed);
        break;
      }
      case 5:
        for (int k = 0; k + 1 < k2::kDepthPacketsPerSubImage; ++k) {
          parser.addPacket(full, k2::TransferStatus::Completed);
        }
        parser.addPacket(lastPacket(in), k2::TransferStatus::Completed);
        break;
      default: {
        // An isochronous transfer: packets at i * stride, lengths as the
        // input says (even longer than the stride, or past the buffer).
        const size_t packets = 1 + in.u8() % 8;
        const size_t stride = in.u8() % 2 == 0 ? k2::kDepthPacketBytes : 1 + in.u16();
        const size_t shortfall = std::min<size_t>(in.u8() % 64, packets * stride);
        std::vector<uint8_t> buffer(packets * stride - shortfall, 0x22);
        std::vector<k2::IsoPacketResult> results(packets);
        for (k2::IsoPacketResult& r : results) {
          const uint8_t kind = in.u8();
          r.actual_length = kind % 4 == 0 ? in.u32() : static_cast<uint32_t>(stride - kind % 3);
          r.status = kind % 16 == 15 ? k2::TransferStatus::Error : k2::TransferStatus::Completed;
        }
        k2::CompletedTransfer transfer;
        transfer.endpoint = k2::kDepthEndpoint;
        transfer.data = buffer;
        transfer.packet_stride = stride;
        transfer.packets = results;
        parser.addTransfer(transfer);
        break;
      }
    }
  }
  return 0;
}
