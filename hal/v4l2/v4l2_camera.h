#pragma once
// An RGB-D camera made of two V4L2 capture nodes: a depth node (Z16 or Y16,
// 16-bit values times depth_scale_mm give millimetres) and a colour node
// (YUYV, MJPG or RGB3), e.g. a RealSense or an Orbbec under uvcvideo.
//
// Each node is negotiated at start() (a node that does not offer the
// configured format and size is refused with the list of what it offers),
// then streams into 4 mmap buffers. One thread polls both nodes and takes
// the newest ready buffer of each (older ready ones go back to the driver
// unread: a slow reader keeps up with the present and serves both nodes),
// converts them and queues them again. Depth and colour
// images are paired by buffer timestamp (frame_pairer.h): a pair becomes one
// RgbdFrame stamped with the depth buffer's timestamp and sequence, with the
// camera model of the camera file. Unpaired images are dropped and counted
// (counts()), buffers the driver flags as erroneous or that are too short
// too (counts().corrupt).
//
// Faults: a node that fails while streaming (VIDIOC_DQBUF/QBUF error such as
// ENODEV after an unplug, or POLLERR with nothing to dequeue) stops both
// nodes and shows as Disconnected("<node>: VIDIOC_DQBUF: No such device");
// then both are reopened and renegotiated with a backoff (100 ms, doubling,
// at most 2 s, on the camera's Clock) until they stream again: Reconnected.
//
// Settings ([camera.v4l2]):
//   depth_device = "/dev/video0"
//   color_device = "/dev/video2"
//   depth_format = "Z16"          # "Z16" | "Y16"
//   color_format = "YUYV"         # "YUYV" | "MJPG" | "RGB3"
//   depth_width = 640             # 1 .. 8192, and depth_height
//   depth_height = 480
//   color_width = 640             # 1 .. 8192, and color_height
//   color_height = 480
//   fps = 30.0                    # 1 .. 240, both nodes
//   depth_scale_mm = 1.0          # millimetres per depth unit, > 0 .. 1000
//   camera_file = "cameras/xyz.toml"   # required; relative to the settings file
//   pairing_tolerance_ms = 20     # 0 .. 1000
//   stall_timeout_ms = 300        # base-class stall detection, 1 .. 60000
// The camera file's depth and colour sizes must match the nodes' sizes.

#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <stop_token>
#include <thread>

#include "hal/backend_registry.h"
#include "hal/depth_camera.h"
#include "hal/unique_fd.h"
#include "hal/v4l2/frame_pairer.h"
#include "hal/v4l2/v4l2_device.h"
#include "hal/v4l2/v4l2_pixels.h"
#include "hal/v4l2/v4l2_stream.h"
#include "pipeline/camera/camera_model.h"

namespace lenslet::hal::v4l2 {

struct V4l2CameraOptions {
  FormatRequest depth{"depth", kPixZ16, 640, 480, 30.0};
  FormatRequest color{"colour", kPixYuyv, 640, 480, 30.0};
  double depth_scale_mm = 1.0;
  int64_t pairing_tolerance_ns = 20 * kNsPerMs;
  int64_t reconnect_first_ns = 100 * kNsPerMs;  // backoff after a disconnect, doubling
  int64_t reconnect_max_ns = 2 * kNsPerSecond;
  CameraOptions camera;
};

struct V4l2Counts {
  uint64_t paired = 0;
  uint64_t unpaired_depth = 0;
  uint64_t unpaired_color = 0;
  uint64_t corrupt = 0;  // buffers flagged as erroneous, too short, or undecodable
  uint64_t reconnect_attempts = 0;
  uint64_t skipped = 0;  // ready buffers let go unread for a newer one (a slow reader)
};

class V4l2Camera final : public DepthCamera {
 public:
  // Throws std::invalid_argument for null devices or impossible options,
  // std::runtime_error if the wake-up eventfd cannot be made.
  V4l2Camera(Clock& clock, std::unique_ptr<V4l2Device> depth, std::unique_ptr<V4l2Device> color,
             CameraModel model, V4l2CameraOptions options);
  ~V4l2Camera() override;

  // The "v4l2" camera backend's factory (settings above).
  // Runs on: any thread (start-up).
  static Result<std::unique_ptr<DepthCamera>> create(const BackendContext& ctx);

  // Runs on: any thread.
  V4l2Counts counts() const;
  std::string backendCounters() const override;

 protected:
  Status startDevice() override;
  void stopDevice() override;

 private:
  void run(const std::stop_token& stop, std::unique_ptr<Clock::Waiter> waiter);
  // Takes both nodes' newest ready buffers, converts them into the pairer
  // and queues them again; an Error when a node failed.
  Status serve(short depth_revents, short color_revents);
  // The newest buffer of a node poll() reported on; an Error for POLLERR
  // with nothing to dequeue.
  static Result<std::optional<V4l2Stream::Held>> take(V4l2Stream& stream, short revents);
  void convert(const V4l2Stream& stream, const V4l2Stream::Held& held, bool depth);
  Status startStreams();
  void stopStreams();
  // Reopens with backoff; false when asked to stop first.
  bool reconnect(const std::stop_token& stop, Clock::Waiter& waiter);
  void deliverPairs();
  void publishCounts();

  std::unique_ptr<V4l2Device> depth_device_;
  std::unique_ptr<V4l2Device> color_device_;
  const CameraModel model_;
  const V4l2CameraOptions options_;
  V4l2Stream depth_stream_;
  V4l2Stream color_stream_;
  FramePairer pairer_;
  uint64_t corrupt_ = 0;                   // camera thread
  bool clock_warned_[2] = {false, false};  // depth, colour: the timestamp warning given
  uint64_t attempts_ = 0;                  // camera thread
  UniqueFd wake_fd_;                       // stop() wakes the polling thread through it

  mutable std::mutex counts_mutex_;
  V4l2Counts counts_;

  std::jthread thread_;  // last: joined before the rest is destroyed
};

}  // namespace lenslet::hal::v4l2
