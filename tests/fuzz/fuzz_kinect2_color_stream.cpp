// Reassembly of the Kinect v2's colour stream (hal/kinect2/color_stream_parser.h)
// from a script of transfers: any bytes of any length, a whole frame message
// around a JPEG-like payload from the input (split into transfers, perhaps
// damaged or cut short), or a reset. Every frame handed over must be a JPEG
// from its SOI to its EOI, as the parser promises.
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <span>
#include <vector>

#include "hal/kinect2/color_stream_parser.h"

#include "fuzz_input.h"

namespace k2 = lenslet::hal::kinect2;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  lenslet::fuzz::FuzzInput in(data, size);
  const size_t transfer_bytes = size_t{64} << (in.u8() % 9);  // 64 B .. 16 KiB
  k2::ColorStreamParser parser(transfer_bytes, [](const k2::ColorJpegFrame& frame) {
    const std::span<const uint8_t> j = frame.jpeg;
    if (j.size() < 4 || j[0] != 0xFF || j[1] != 0xD8 || j[j.size() - 2] != 0xFF ||
        j[j.size() - 1] != 0xD9) {
      std::fprintf(stderr, "a colour frame of %zu bytes that is not SOI..EOI\n", j.size());
      std::abort();
    }
  });
  for (int step = 0; step < 64 && !in.empty(); ++step) {
    switch (in.u8() % 4) {
      case 0: {
        std::vector<uint8_t> transfer(in.u16() % (transfer_bytes + 1));
        in.fill(transfer);
        parser.addTransfer(transfer);
        break;
      }
      case 1:
        parser.reset();
        break;
      default: {
        // SOI, payload, EOI, wrapped as the device sends it.
        std::vector<uint8_t> jpeg = {0xFF, 0xD8};
        const std::span<const uint8_t> payload = in.bytes(in.u16() % 4096);
        jpeg.insert(jpeg.end(), payload.begin(), payload.end());
        if (in.u8() % 8 != 0) {
          jpeg.insert(jpeg.end(), {0xFF, 0xD9});
        }
        const uint32_t sequence = in.u8();
        std::vector<uint8_t> message = k2::encodeColorFrame(jpeg, sequence, in.u32(), in.u8() % 64);
        const uint8_t damage = in.u8();
        if (damage % 8 == 1 && !message.empty()) {
          message[in.u16() % message.size()] ^= static_cast<uint8_t>(1 + in.u8() % 255);
        } else if (damage % 8 == 2) {
          message.resize(message.size() - in.u16() % (message.size() + 1));
        }
        for (size_t at = 0; at < message.size(); at += transfer_bytes) {
          const size_t n = std::min(transfer_bytes, message.size() - at);
          parser.addTransfer(std::span<const uint8_t>(message).subspan(at, n));
        }
        break;
      }
    }
  }
  return 0;
}
