#include "hal/kinect1/kinect1_camera.h"

#include <algorithm>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>

#include <sys/time.h>

#include "hal/kinect1/kinect1_depth.h"
#include "hal/settings_reader.h"
#include "pipeline/camera/camera_file.h"

namespace lenslet::hal::kinect1 {
namespace {

constexpr int kLibusbInterrupted = -10;  // LIBUSB_ERROR_INTERRUPTED: a signal, not a fault

std::optional<freenect_frame_mode> findDepthMode(freenect_depth_format format) {
  for (int i = 0; i < freenect_get_depth_mode_count(); ++i) {
    const freenect_frame_mode m = freenect_get_depth_mode(i);
    if (m.is_valid && m.resolution == FREENECT_RESOLUTION_MEDIUM && m.depth_format == format) {
      return m;
    }
  }
  return std::nullopt;
}

std::optional<freenect_frame_mode> findVideoMode(freenect_video_format format) {
  for (int i = 0; i < freenect_get_video_mode_count(); ++i) {
    const freenect_frame_mode m = freenect_get_video_mode(i);
    if (m.is_valid && m.resolution == FREENECT_RESOLUTION_MEDIUM && m.video_format == format) {
      return m;
    }
  }
  return std::nullopt;
}

bool is640x480(const Intrinsics& in) {
  return in.width == kWidth && in.height == kHeight;
}

}  // namespace

Kinect1Camera::Kinect1Camera(Clock& clock, Kinect1Options options, CameraModel model)
    : DepthCamera(clock, options.camera),
      options_(options),
      model_(std::move(model)),
      registered_model_(registeredModel(model_)) {
  if (!is640x480(model_.depth) || !is640x480(model_.color)) {
    throw std::invalid_argument("Kinect1Camera: the model must be 640x480 for both cameras");
  }
  if (options_.index < 0 || options_.reconnect_first_ns <= 0 ||
      options_.reconnect_max_ns < options_.reconnect_first_ns) {
    throw std::invalid_argument("Kinect1Camera: impossible options");
  }
}

Kinect1Camera::~Kinect1Camera() {
  stop();
}

std::string Kinect1Camera::name() const {
  return "kinect1 #" + std::to_string(options_.index);
}

bool Kinect1Camera::libraryRegisters() const {
  const std::lock_guard lock(mode_mutex_);
  return library_registers_;
}

Status Kinect1Camera::openDevice() {
  if (freenect_init(&context_, nullptr) < 0) {
    context_ = nullptr;
    return Error::device(name() + ": freenect_init failed (no USB access?)");
  }
  freenect_set_log_level(context_, FREENECT_LOG_ERROR);
  freenect_select_subdevices(context_, FREENECT_DEVICE_CAMERA);  // no motor, no audio
  const int count = freenect_num_devices(context_);
  if (count <= options_.index) {
    return Error::device(name() + ": no such device (libfreenect sees " +
                         std::to_string(std::max(0, count)) + ")");
  }
  if (freenect_open_device(context_, &device_, options_.index) < 0) {
    device_ = nullptr;
    return Error::device(name() +
                         ": freenect_open_device failed (busy, or no permission: udev rules)");
  }
  // Enumerated, not looked up: a library without registration (fakenect 0.5)
  // asserts when asked for a mode it lacks.
  std::optional<freenect_frame_mode> depth = findDepthMode(FREENECT_DEPTH_REGISTERED);
  const bool registers = depth.has_value();
  if (!depth) {
    depth = findDepthMode(FREENECT_DEPTH_11BIT);
  }
  if (!depth) {
    return Error::device(name() +
                         ": the library offers neither registered nor 11-bit depth at 640x480");
  }
  const std::optional<freenect_frame_mode> video = findVideoMode(FREENECT_VIDEO_RGB);
  if (!video) {
    return Error::device(name() + ": the library offers no 640x480 RGB video mode");
  }
  if (freenect_set_depth_mode(device_, *depth) < 0) {
    return Error::device(name() + ": freenect_set_depth_mode failed");
  }
  if (freenect_set_video_mode(device_, *video) < 0) {
    return Error::device(name() + ": freenect_set_video_mode failed");
  }
  {
    const std::lock_guard lock(mode_mutex_);
    library_registers_ = registers;
  }
  latest_color_ = cv::Mat();
  freenect_set_user(device_, this);
  freenect_set_depth_callback(device_, &Kinect1Camera::onDepth);
  freenect_set_video_callback(device_, &Kinect1Camera::onVideo);
  if (freenect_start_depth(device_) < 0) {
    return Error::device(name() + ": freenect_start_depth failed");
  }
  if (freenect_start_video(device_) < 0) {
    return Error::device(name() + ": freenect_start_video failed");
  }
  return Ok{};
}

void Kinect1Camera::closeDevice() {
  if (device_ != nullptr) {
    freenect_stop_depth(device_);
    freenect_stop_video(device_);
    freenect_close_device(device_);
    device_ = nullptr;
  }
  if (context_ != nullptr) {
    freenect_shutdown(context_);
    context_ = nullptr;
  }
}

Status Kinect1Camera::startDevice() {
  awaiting_first_frame_ = false;
  if (Status s = openDevice(); !s) {
    closeDevice();
    return s;
  }
  std::unique_ptr<Clock::Waiter> waiter = clock().createWaiter();
  thread_ = std::jthread(
      [this, w = std::move(waiter)](std::stop_token stop) mutable { run(stop, std::move(w)); });
  return Ok{};
}

void Kinect1Camera::stopDevice() {
  if (thread_.joinable()) {
    thread_.request_stop();
    thread_.join();
  }
  closeDevice();
}

void Kinect1Camera::onDepth(freenect_device* dev, void* data, uint32_t /*timestamp*/) {
  static_cast<Kinect1Camera*>(freenect_get_user(dev))->depthArrived(data);
}

void Kinect1Camera::onVideo(freenect_device* dev, void* data, uint32_t /*timestamp*/) {
  static_cast<Kinect1Camera*>(freenect_get_user(dev))->videoArrived(static_cast<uint8_t*>(data));
}

void Kinect1Camera::videoArrived(const uint8_t* rgb) {
  cv::Mat bgr(kHeight, kWidth, CV_8UC3);
  for (int r = 0; r < kHeight; ++r) {
    const uint8_t* in = rgb + static_cast<size_t>(r) * kWidth * 3;
    auto* out = bgr.ptr<cv::Vec3b>(r);
    for (int c = 0; c < kWidth; ++c, in += 3) {
      out[c] = cv::Vec3b(in[2], in[1], in[0]);
    }
  }
  latest_color_ = std::move(bgr);
}

void Kinect1Camera::depthArrived(const void* data) {
  const uint64_t sequence = depth_count_++;
  if (latest_color_.empty()) {
    return;  // no colour yet: nothing to pair with
  }
  if (awaiting_first_frame_) {
    awaiting_first_frame_ = false;
    notifyReconnected();
  }
  RgbdFrame frame;
  frame.depth_mm =
      libraryRegisters() ? registeredToMm(data) : registerToColor(rawToMm(data), model_);
  frame.color = latest_color_.clone();
  frame.camera = registered_model_;
  frame.sequence = sequence;
  frame.timestamp_ns = clock().nowNs();
  deliverFrame(std::move(frame));
}

bool Kinect1Camera::reopen(const std::stop_token& stop, Clock::Waiter& waiter) {
  int64_t backoff = options_.reconnect_first_ns;
  for (;;) {
    if (!waiter.sleepUntil(clock().nowNs() + backoff, stop)) {
      return false;
    }
    if (openDevice()) {
      awaiting_first_frame_ = true;
      return true;
    }
    closeDevice();
    backoff = std::min(backoff * 2, options_.reconnect_max_ns);
  }
}

void Kinect1Camera::run(const std::stop_token& stop, std::unique_ptr<Clock::Waiter> waiter) {
  while (!stop.stop_requested()) {
    timeval timeout{0, 100'000};  // wake for stop() at least every 100 ms
    const int r = freenect_process_events_timeout(context_, &timeout);
    if (r >= 0 || r == kLibusbInterrupted) {
      continue;
    }
    if (!awaiting_first_frame_) {
      notifyDisconnected(name() + ": freenect_process_events failed (" + std::to_string(r) + ")");
    }
    closeDevice();
    if (!reopen(stop, *waiter)) {
      return;
    }
  }
}

Result<std::unique_ptr<DepthCamera>> Kinect1Camera::create(const BackendContext& ctx) {
  SettingsReader reader(ctx);
  Kinect1Options options;
  std::string camera_file;
  int64_t stall_timeout_ms = options.camera.stall_timeout_ns / kNsPerMs;
  reader.integer("index", 0, 15, options.index);
  reader.text("camera_file", camera_file);
  reader.integer("stall_timeout_ms", int64_t{1}, int64_t{60'000}, stall_timeout_ms);
  if (Status status = reader.finish(); !status) {
    return status.error();
  }
  options.camera.stall_timeout_ns = stall_timeout_ms * kNsPerMs;
  CameraModel model = defaultKinect1Model();
  if (!camera_file.empty()) {
    const std::filesystem::path path = ctx.base_dir / camera_file;
    Result<CameraModel> loaded = loadCameraFile(path);
    if (!loaded) {
      return loaded.error();
    }
    if (!is640x480(loaded->depth) || !is640x480(loaded->color)) {
      return Error::configuration(
          path.string() + ": a Kinect v1 model needs 640x480 [depth] and [color], not " +
          std::to_string(loaded->depth.width) + "x" + std::to_string(loaded->depth.height) +
          " and " + std::to_string(loaded->color.width) + "x" +
          std::to_string(loaded->color.height));
    }
    model = std::move(loaded).value();
  }
  return std::unique_ptr<DepthCamera>(
      std::make_unique<Kinect1Camera>(ctx.clock, options, std::move(model)));
}

}  // namespace lenslet::hal::kinect1
