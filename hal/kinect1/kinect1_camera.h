#pragma once
// Kinect v1 (Xbox 360 / Kinect for Windows) through libfreenect 0.5: depth
// registered to the 640x480 RGB colour image, in millimetres.
//
// start() opens the device's camera subdevice (no motor, no audio), asks for
// FREENECT_DEPTH_REGISTERED (or, where the library offers only 11-bit
// disparity, as fakenect 0.5 does, converts and registers it in software:
// kinect1_depth.h) and RGB at FREENECT_RESOLUTION_MEDIUM, and starts a
// thread that runs freenect_process_events_timeout (100 ms, so that stop()
// is prompt). The callbacks run on that thread: each depth image becomes one
// RgbdFrame with the newest colour image (frames wait for the first colour
// image), its sequence counts depth images and its timestamp is the camera
// Clock's time at the callback (the Kinect's own 32-bit timestamps are on
// no host clock).
//
// Faults: freenect_process_events failing (the device went away; fakenect at
// the end of its recording) shows as Disconnected("kinect1 #0:
// freenect_process_events failed (-1)"); then the device is closed and
// reopened with a backoff (200 ms, doubling, at most 2 s). Reconnected is
// reported once a reopened device delivers its first depth image, so a
// device that opens but does not stream stays Disconnected.
//
// Settings ([camera.kinect1]):
//   index = 0                  # which Kinect, 0 .. 15, in libfreenect's order
//   camera_file = "cameras/kinect1.toml"  # optional; 640x480 depth and colour;
//                              # relative to the settings file. Default: the
//                              # typical model in kinect1_depth.h
//   stall_timeout_ms = 300     # base-class stall detection, 1 .. 60000

#include <cstdint>
#include <memory>
#include <mutex>
#include <stop_token>
#include <thread>

#include <libfreenect.h>
#include <opencv2/core/mat.hpp>

#include "hal/backend_registry.h"
#include "hal/depth_camera.h"
#include "pipeline/camera/camera_model.h"

namespace lenslet::hal::kinect1 {

struct Kinect1Options {
  int index = 0;
  int64_t reconnect_first_ns = 200 * kNsPerMs;
  int64_t reconnect_max_ns = 2 * kNsPerSecond;
  CameraOptions camera;
};

class Kinect1Camera final : public DepthCamera {
 public:
  // `model`: both cameras 640x480 (std::invalid_argument otherwise).
  Kinect1Camera(Clock& clock, Kinect1Options options, CameraModel model);
  ~Kinect1Camera() override;

  // The "kinect1" camera backend's factory (settings above).
  // Runs on: any thread (start-up).
  static Result<std::unique_ptr<DepthCamera>> create(const BackendContext& ctx);

  // Whether the library registers depth itself (false: software path).
  // Runs on: any thread, after start().
  bool libraryRegisters() const;

 protected:
  Status startDevice() override;
  void stopDevice() override;

 private:
  Status openDevice();
  void closeDevice();
  void run(const std::stop_token& stop, std::unique_ptr<Clock::Waiter> waiter);
  bool reopen(const std::stop_token& stop, Clock::Waiter& waiter);
  std::string name() const;

  static void onDepth(freenect_device* dev, void* data, uint32_t timestamp);
  static void onVideo(freenect_device* dev, void* data, uint32_t timestamp);
  void depthArrived(const void* data);
  void videoArrived(const uint8_t* rgb);

  const Kinect1Options options_;
  const CameraModel model_;             // depth camera + colour camera
  const CameraModel registered_model_;  // what frames carry
  freenect_context* context_ = nullptr;
  freenect_device* device_ = nullptr;

  mutable std::mutex mode_mutex_;
  bool library_registers_ = false;

  // Camera thread only (callbacks run inside freenect_process_events).
  cv::Mat latest_color_;
  uint64_t depth_count_ = 0;
  bool awaiting_first_frame_ = false;  // after a reopen: Reconnected comes with it

  std::jthread thread_;  // last: joined before the rest is destroyed
};

}  // namespace lenslet::hal::kinect1
