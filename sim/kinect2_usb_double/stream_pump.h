#pragma once
// The streams of the Kinect v2 USB double, one frame at a time: a colour
// frame (header, JPEG, padding, filler, footer) cut into bulk transfers of
// the pool's size, and a depth frame as isochronous packets of 8 x 33792 +
// 28312 bytes per sub-image with zero-length packets between sub-images
// (docs/spec/kinect2-usb.md §3, §4), packed into transfers of the pool's size.
// Runs on: the double's stream thread.

#include <cstdint>
#include <span>
#include <vector>

#include "hal/kinect2/usb_transport.h"

namespace lenslet::sim::kinect2_usb_double {

// A pool the host submitted: its shape and where completed transfers go.
struct StreamPool {
  hal::kinect2::StreamPoolConfig config;
  hal::kinect2::TransferCallback callback;
};

// What every frame sends (the same content; sequence and timestamp differ).
struct StreamContent {
  std::span<const uint8_t> jpeg;       // one colour JPEG; empty: no colour
  std::span<const uint8_t> raw_depth;  // kRawFrameBytes, else no depth
  int zero_packets_between = 2;        // zero-length iso packets after each sub-image
};

// The faults injected into one frame.
struct FrameFaults {
  bool corrupt_color_footer = false;
  bool short_color_transfer = false;     // the first colour transfer loses its second half
  bool fail_depth_transfers = false;     // every depth transfer completes with an error
  std::vector<int> dropped_iso_packets;  // 0 .. 89, arriving failed
};

// Sends frame `frame` to the pools present (null: that stream is not running).
void pumpFrame(uint32_t frame, const StreamContent& content, const FrameFaults& faults,
               const StreamPool* color, const StreamPool* depth);

}  // namespace lenslet::sim::kinect2_usb_double
