#include "hal/v4l2/v4l2_camera.h"

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <stdexcept>
#include <string>
#include <utility>

#include <fmt/format.h>
#include <poll.h>

#include "hal/settings_reader.h"
#include "hal/v4l2/linux_v4l2_device.h"
#include "hal/v4l2/v4l2_log.h"
#include "pipeline/camera/camera_file.h"

namespace lenslet::hal::v4l2 {
namespace {

uint32_t pixelFormatOf(const std::string& name) {
  if (name == "Z16")
    return kPixZ16;
  if (name == "Y16")
    return kPixY16;
  if (name == "YUYV")
    return kPixYuyv;
  if (name == "MJPG")
    return kPixMjpeg;
  return kPixRgb24;  // "RGB3"; the reader accepted nothing else
}

std::unique_ptr<V4l2Device> required(std::unique_ptr<V4l2Device> device) {
  if (!device) {
    throw std::invalid_argument("V4l2Camera: a device is missing");
  }
  return device;
}

void checkOptions(const V4l2CameraOptions& o) {
  const bool depth_ok = o.depth.pixelformat == kPixZ16 || o.depth.pixelformat == kPixY16;
  const bool color_ok = o.color.pixelformat == kPixYuyv || o.color.pixelformat == kPixMjpeg ||
                        o.color.pixelformat == kPixRgb24;
  if (!depth_ok || !color_ok || o.depth.width == 0 || o.depth.height == 0 || o.color.width == 0 ||
      o.color.height == 0 || !(o.depth_scale_mm > 0.0) || o.pairing_tolerance_ns < 0 ||
      o.reconnect_first_ns <= 0 || o.reconnect_max_ns < o.reconnect_first_ns) {
    throw std::invalid_argument("V4l2Camera: impossible options");
  }
}

}  // namespace

V4l2Camera::V4l2Camera(Clock& clock, std::unique_ptr<V4l2Device> depth,
                       std::unique_ptr<V4l2Device> color, CameraModel model,
                       V4l2CameraOptions options)
    : DepthCamera(clock, options.camera),
      depth_device_(required(std::move(depth))),
      color_device_(required(std::move(color))),
      model_(std::move(model)),
      options_(std::move(options)),
      depth_stream_(*depth_device_, options_.depth),
      color_stream_(*color_device_, options_.color),
      pairer_(options_.pairing_tolerance_ns) {
  checkOptions(options_);
  Result<UniqueFd> wake = makeEventFd();
  if (!wake) {
    throw std::runtime_error("V4l2Camera: " + wake.error().message);
  }
  wake_fd_ = std::move(wake).value();
}

V4l2Camera::~V4l2Camera() {
  stop();
}

V4l2Counts V4l2Camera::counts() const {
  const std::lock_guard lock(counts_mutex_);
  return counts_;
}

std::string V4l2Camera::backendCounters() const {
  const V4l2Counts c = counts();
  return fmt::format(
      "v4l2 {} paired, {} depth and {} colour unpaired, {} corrupt, {} skipped (reader slow), {} "
      "reconnect attempts",
      c.paired, c.unpaired_depth, c.unpaired_color, c.corrupt, c.skipped, c.reconnect_attempts);
}

void V4l2Camera::publishCounts() {
  const PairingCounts& p = pairer_.counts();
  const std::lock_guard lock(counts_mutex_);
  counts_ =
      V4l2Counts{p.paired, p.unpaired_depth, p.unpaired_color,
                 corrupt_, attempts_,        depth_stream_.skipped() + color_stream_.skipped()};
}

Status V4l2Camera::startStreams() {
  if (Status s = depth_stream_.start(); !s) {
    return s;
  }
  if (Status s = color_stream_.start(); !s) {
    depth_stream_.stop();
    return s;
  }
  return Ok{};
}

void V4l2Camera::stopStreams() {
  depth_stream_.stop();
  color_stream_.stop();
}

Status V4l2Camera::startDevice() {
  // The pairer keeps its counts across start() so that counts() stays
  // monotonic; waiting images belong to the previous run.
  pairer_.clear();
  (void)drainEventFd(wake_fd_.get());
  if (Status s = startStreams(); !s) {
    return s;
  }
  std::unique_ptr<Clock::Waiter> waiter = clock().createWaiter();
  thread_ = std::jthread(
      [this, w = std::move(waiter)](std::stop_token stop) mutable { run(stop, std::move(w)); });
  return Ok{};
}

void V4l2Camera::stopDevice() {
  if (thread_.joinable()) {
    thread_.request_stop();
    signalEventFd(wake_fd_.get());
    thread_.join();
  }
  stopStreams();
}

Result<std::optional<V4l2Stream::Held>> V4l2Camera::take(V4l2Stream& stream, short revents) {
  const short failed = POLLERR | POLLHUP | POLLNVAL;
  if ((revents & (POLLIN | failed)) == 0) {
    return std::optional<V4l2Stream::Held>{};
  }
  Result<std::optional<V4l2Stream::Held>> held = stream.takeNewest();
  if (held && !held->has_value() && (revents & failed) != 0) {
    return Error::device(stream.path() + ": poll: the node reports an error");
  }
  return held;
}

void V4l2Camera::convert(const V4l2Stream& stream, const V4l2Stream::Held& held, bool depth) {
  const DequeuedBuffer& buffer = held.buffer;
  if (buffer.error) {
    ++corrupt_;
    return;
  }
  Result<cv::Mat> image = depth ? depthToMillimetres(held.data, buffer.bytesused, stream.format(),
                                                     options_.depth_scale_mm)
                                : colorToBgr(held.data, buffer.bytesused, stream.format());
  if (!image) {
    ++corrupt_;
    return;
  }
  // Only a CLOCK_MONOTONIC timestamp is a capture time on our clock; a
  // copied or unknown one (a loopback, some drivers) is replaced by the
  // dequeue time, so that depth and colour pair by arrival.
  int64_t timestamp_ns = buffer.timestamp_ns;
  if (buffer.clock != TimestampClock::Monotonic) {
    timestamp_ns = clock().nowNs();
    if (!clock_warned_[depth ? 0 : 1]) {
      clock_warned_[depth ? 0 : 1] = true;
      hal::log(logV4l2(), LogLevel::Warning,
               "{} node: buffer timestamps are {}, not CLOCK_MONOTONIC; frames are stamped when "
               "dequeued",
               depth ? "depth" : "colour",
               buffer.clock == TimestampClock::Copy ? "copied" : "of an unknown clock");
    }
  }
  CapturedImage captured{std::move(image).value(), timestamp_ns, buffer.sequence};
  if (depth) {
    pairer_.addDepth(std::move(captured));
  } else {
    pairer_.addColor(std::move(captured));
  }
}

Status V4l2Camera::serve(short depth_revents, short color_revents) {
  // Both nodes' newest buffers are taken before either is converted: a
  // conversion that outlasts a frame period (a loaded CPU) must not make
  // the other node's buffer a period or more younger than this one, or
  // the two would never pair.
  Result<std::optional<V4l2Stream::Held>> depth = take(depth_stream_, depth_revents);
  if (!depth) {
    return depth.error();
  }
  Result<std::optional<V4l2Stream::Held>> color = take(color_stream_, color_revents);
  if (!color) {
    return color.error();
  }
  Status status = Ok{};
  if (depth->has_value()) {
    convert(depth_stream_, **depth, true);
    status = depth_stream_.release(**depth);
  }
  if (color->has_value()) {
    convert(color_stream_, **color, false);
    if (Status released = color_stream_.release(**color); status && !released) {
      status = released;
    }
  }
  return status;
}

void V4l2Camera::deliverPairs() {
  while (std::optional<CapturedPair> pair = pairer_.next()) {
    RgbdFrame frame;
    frame.depth_mm = std::move(pair->depth.image);
    frame.color = std::move(pair->color.image);
    frame.camera = model_;
    frame.sequence = pair->depth.sequence;
    frame.timestamp_ns = pair->depth.timestamp_ns;
    publishCounts();
    deliverFrame(std::move(frame));
  }
  publishCounts();
}

bool V4l2Camera::reconnect(const std::stop_token& stop, Clock::Waiter& waiter) {
  int64_t backoff = options_.reconnect_first_ns;
  for (;;) {
    if (!waiter.sleepUntil(clock().nowNs() + backoff, stop)) {
      return false;
    }
    ++attempts_;
    publishCounts();
    if (startStreams()) {
      pairer_.clear();
      notifyReconnected();
      return true;
    }
    backoff = std::min(backoff * 2, options_.reconnect_max_ns);
  }
}

void V4l2Camera::run(const std::stop_token& stop, std::unique_ptr<Clock::Waiter> waiter) {
  while (!stop.stop_requested()) {
    pollfd fds[3] = {{depth_stream_.pollFd(), POLLIN, 0},
                     {color_stream_.pollFd(), POLLIN, 0},
                     {wake_fd_.get(), POLLIN, 0}};
    Status status = Ok{};
    const int r = ::poll(fds, 3, -1);
    if (r < 0) {
      if (errno == EINTR) {
        continue;
      }
      status = Error::device(std::string("poll: ") + std::strerror(errno));
    }
    if (stop.stop_requested()) {
      return;
    }
    if (status) {
      status = serve(fds[0].revents, fds[1].revents);
    }
    if (!status) {
      stopStreams();
      notifyDisconnected(status.error().message);
      if (!reconnect(stop, *waiter)) {
        return;
      }
      continue;
    }
    deliverPairs();
  }
}

Result<std::unique_ptr<DepthCamera>> V4l2Camera::create(const BackendContext& ctx) {
  SettingsReader reader(ctx);
  V4l2CameraOptions options;
  std::string depth_device = "/dev/video0";
  std::string color_device = "/dev/video2";
  std::string depth_format = "Z16";
  std::string color_format = "YUYV";
  int depth_width = 640, depth_height = 480, color_width = 640, color_height = 480;
  double fps = 30.0;
  int64_t tolerance_ms = 20;
  int64_t stall_timeout_ms = options.camera.stall_timeout_ns / kNsPerMs;
  std::string camera_file;
  reader.text("depth_device", depth_device);
  reader.text("color_device", color_device);
  reader.oneOf("depth_format", {"Z16", "Y16"}, depth_format);
  reader.oneOf("color_format", {"YUYV", "MJPG", "RGB3"}, color_format);
  reader.integer("depth_width", 1, 8192, depth_width);
  reader.integer("depth_height", 1, 8192, depth_height);
  reader.integer("color_width", 1, 8192, color_width);
  reader.integer("color_height", 1, 8192, color_height);
  reader.number("fps", 1.0, 240.0, fps);
  reader.number("depth_scale_mm", 1e-6, 1000.0, options.depth_scale_mm);
  reader.integer("pairing_tolerance_ms", int64_t{0}, int64_t{1000}, tolerance_ms);
  reader.integer("stall_timeout_ms", int64_t{1}, int64_t{60'000}, stall_timeout_ms);
  reader.text("camera_file", camera_file);
  if (!reader.failed() && camera_file.empty()) {
    reader.failTable("needs camera_file (the depth and colour cameras' model)");
  }
  if (!reader.failed() && depth_device == color_device) {
    reader.fail("color_device", "must differ from depth_device ('" + depth_device + "')");
  }
  if (!reader.failed() && color_format == "YUYV" && color_width % 2 != 0) {
    reader.fail("color_width", "must be even for YUYV, not " + std::to_string(color_width));
  }
  if (Status status = reader.finish(); !status) {
    return status.error();
  }
  options.depth =
      FormatRequest{"depth", pixelFormatOf(depth_format), static_cast<uint32_t>(depth_width),
                    static_cast<uint32_t>(depth_height), fps};
  options.color =
      FormatRequest{"colour", pixelFormatOf(color_format), static_cast<uint32_t>(color_width),
                    static_cast<uint32_t>(color_height), fps};
  options.pairing_tolerance_ns = tolerance_ms * kNsPerMs;
  options.camera.stall_timeout_ns = stall_timeout_ms * kNsPerMs;

  const std::filesystem::path model_path = ctx.base_dir / camera_file;
  Result<CameraModel> model = loadCameraFile(model_path);
  if (!model) {
    return model.error();
  }
  const auto mismatch = [&](const std::string& which, const Intrinsics& in, int w, int h) {
    return Error::configuration(
        model_path.string() + ": [" + which + "] is " + std::to_string(in.width) + "x" +
        std::to_string(in.height) + ", but " + reader.dotted(which + "_width") + " x " +
        reader.dotted(which + "_height") + " is " + std::to_string(w) + "x" + std::to_string(h));
  };
  if (model->depth.width != depth_width || model->depth.height != depth_height) {
    return mismatch("depth", model->depth, depth_width, depth_height);
  }
  if (model->color.width != color_width || model->color.height != color_height) {
    return mismatch("color", model->color, color_width, color_height);
  }
  return std::unique_ptr<DepthCamera>(
      std::make_unique<V4l2Camera>(ctx.clock, std::make_unique<LinuxV4l2Device>(depth_device),
                                   std::make_unique<LinuxV4l2Device>(color_device),
                                   std::move(model).value(), std::move(options)));
}

}  // namespace lenslet::hal::v4l2
