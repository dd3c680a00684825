#pragma once
// The Kinect v2 as a DepthCamera, over our own USB driver (usb_transport.h,
// kinect2_device.h). Depth and colour are reassembled on the transport's
// event thread, then decoded on a worker thread (kinect2::DepthDecoder, the
// colour JPEG with libjpeg-turbo), paired by device timestamp, registered
// (kinect2::Registration) and delivered as one RgbdFrame: undistorted depth
// and the colour registered to it, both 512x424, un-mirrored, with the
// camera model of the device's own parameters. The frame's sequence is the
// depth footer's, its timestamp the depth footer's (0.125 ms ticks) in ns.
// The 1920x1080 JPEG that was paired and decoded for the frame comes along
// unchanged as RgbdFrame::color_as_sent (so that a recording can keep it).
// The decoded colour itself (at color_scale, below) comes as
// RgbdFrame::fine_color with the unit's polynomial colour model
// (kinect2::ColorModel) and the registration's occlusion mask, so that
// polygon shading samples it per hit at the colour camera's resolution.
//
// Threads: the event thread only copies (newest raw depth wins, the last few
// colour JPEGs are kept); the worker decodes and delivers; a supervisor
// thread notices an unplug or repeated USB errors, reports Disconnected and
// reopens the device with backoff (100 ms doubling to 2 s) until it is back,
// then reports Reconnected. Nothing needs a restart.
//
// Settings ([camera.kinect2]):
//   serial = ""                  # "" = the first Kinect v2 found
//   bilateral_filter = true      # depth decoder's joint bilateral filter
//   edge_aware_filter = true     # depth decoder's edge-aware filter and range clip
//   max_depth_mm = 4500.0        # 600 .. 12000
//   pairing_tolerance_ms = 20.0  # 0 .. 100: colour and depth pair if their
//                                # timestamps differ by no more
//   stall_timeout_ms = 300       # base-class stall detection, 1 .. 60000
//   color_scale = "auto"         # the JPEG decode's size: "1/8" .. "8/8" of
//                                # 1920x1080, or "auto": the smallest that keeps
//                                # what the EIA shows (kinect2/color_scale.h) for
//   reconstructed_per_depth_pixel = 2.0  # 0.1 .. 20: EIA reconstructed pixels a
//                                # depth pixel spans (1 = the paper's mapping)

#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <stop_token>
#include <string>
#include <thread>
#include <vector>

#include "hal/backend_registry.h"
#include "hal/depth_camera.h"
#include "hal/kinect2/color_stream_parser.h"
#include "hal/kinect2/depth_stream_parser.h"
#include "hal/kinect2/kinect2_device.h"
#include "hal/kinect2/usb_transport.h"
#include "pipeline/kinect2/depth_decoder.h"

namespace lenslet::hal::kinect2 {

// How long the decode thread took over one delivered frame, by stage.
struct Kinect2DecodeTimes {
  uint32_t sequence = 0;  // the frame's (RgbdFrame::sequence)
  int64_t colour_ns = 0;  // the 1920x1080 JPEG
  int64_t depth_ns = 0;   // kinect2::DepthDecoder
  int64_t register_ns = 0;
  // The same on the decode thread's CPU clock (time it actually ran).
  int64_t colour_cpu_ns = 0, depth_cpu_ns = 0, register_cpu_ns = 0;
};

struct Kinect2CameraOptions {
  std::string serial;  // "" = first found
  lenslet::kinect2::DepthDecoderOptions decoder;
  double pairing_tolerance_ms = 20.0;
  int color_scale_eighths = 0;  // 1 .. 8, or 0: auto from the line below
  double reconstructed_per_depth_pixel = 2.0;
  CameraOptions camera;
  Kinect2DeviceOptions device;
  int64_t reconnect_min_ms = 100;
  int64_t reconnect_max_ms = 2000;
  int usb_errors_before_disconnect = 30;  // consecutive failed transfers
  // A probe for benchmarks: called on the decode thread for each frame just
  // before it is delivered. Must not block.
  std::function<void(const Kinect2DecodeTimes&)> on_decoded;
};

struct Kinect2CameraStats {
  uint64_t depth_frames = 0;    // raw frames reassembled
  uint64_t color_frames = 0;    // JPEG frames reassembled
  uint64_t depth_replaced = 0;  // raw frames replaced before the worker took them
  uint64_t decode_errors = 0;   // colour JPEGs that did not decode
  uint64_t reconnects = 0;
  DepthStreamStats depth_stream;  // of the current session
  ColorStreamStats color_stream;
  std::string last_open_error;  // the last failed reopen, for diagnosis
};

class Kinect2Camera final : public DepthCamera {
 public:
  Kinect2Camera(Clock& clock, std::shared_ptr<UsbTransport> transport,
                Kinect2CameraOptions options = {});
  ~Kinect2Camera() override;

  // The "kinect2" backend's factory (settings above), over libusb.
  static Result<std::unique_ptr<DepthCamera>> create(const BackendContext& ctx);

  // Runs on: any thread.
  Kinect2CameraStats kinect2Stats() const;
  // What the last start read from the device (serial, firmware, ...).
  std::optional<Kinect2DeviceData> deviceData() const;

 protected:
  Status startDevice() override;
  void stopDevice() override;

 private:
  struct Session;
  struct Decoding;
  struct ColorJpeg {
    std::vector<uint8_t> bytes;
    uint32_t timestamp = 0;
  };

  Result<std::unique_ptr<Session>> openSession();
  void closeSession(std::unique_ptr<Session> session, bool gone);
  void supervise(const std::stop_token& stop);
  void work(const std::stop_token& stop);
  void onTransferFailed(TransferStatus status, const std::string& what);
  void lose(const std::string& reason);

  const std::shared_ptr<UsbTransport> transport_;
  const Kinect2CameraOptions options_;

  std::unique_ptr<Session> session_;  // event loop (start/stop) and supervisor, never both

  mutable std::mutex mutex_;  // everything below
  std::condition_variable_any wake_;
  std::shared_ptr<const Decoding> decoding_;
  uint64_t generation_ = 0;  // bumped per session: stale work is not delivered
  bool accepting_ = false;
  std::vector<uint8_t> pending_raw_;
  bool have_raw_ = false;
  uint32_t raw_sequence_ = 0;
  uint32_t raw_timestamp_ = 0;
  std::deque<ColorJpeg> colors_;
  bool lost_ = false;
  bool lost_gone_ = false;
  std::string lost_reason_;
  int consecutive_errors_ = 0;
  std::optional<Kinect2DeviceData> device_data_;
  Kinect2CameraStats stats_;

  std::jthread worker_;
  std::jthread supervisor_;
};

// Registers camera backend "kinect2" and its probe (attached Kinect v2s with
// serial and firmware, or the problem that keeps one from opening).
void registerKinect2Backend();

// The probe over a given transport (the registered one uses libusb).
std::vector<CameraInfo> probeKinect2(UsbTransport& transport);

}  // namespace lenslet::hal::kinect2
