#include "hal/kinect2/kinect2_camera.h"

#include <algorithm>
#include <chrono>
#include <ctime>
#include <exception>
#include <memory>
#include <utility>
#include <vector>

#include "hal/kinect2/color_jpeg_decoder.h"
#include "hal/kinect2/libusb_transport.h"
#include "hal/log.h"
#include "hal/settings_reader.h"
#include "pipeline/kinect2/color_model.h"
#include "pipeline/kinect2/color_scale.h"
#include "pipeline/kinect2/device_params.h"
#include "pipeline/kinect2/registration.h"

namespace lenslet::hal::kinect2 {

namespace k2 = lenslet::kinect2;

namespace {

constexpr int64_t kNsPerTick = 125'000;  // device timestamps are 0.125 ms
constexpr size_t kColorsKept = 4;

LENSLET_LOG_DEFINE_CATEGORY(Kinect2, "kinect2")

// This thread's CPU time, for the on_decoded probe (not a Clock: it is what
// the thread ran, not when).
int64_t threadCpuNs() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<int64_t>(t.tv_sec) * kNsPerSecond + t.tv_nsec;
}

}  // namespace

// What decoding needs from one session's device parameters.
struct Kinect2Camera::Decoding {
  Decoding(const k2::DepthCameraParams& depth, const k2::P0Tables& p0,
           const k2::ColorCameraParams& color, const Kinect2CameraOptions& options)
      : decoder(depth, p0, options.decoder),
        registration(depth, color),
        model(registration.cameraModel()),
        color_eighths(
            options.color_scale_eighths > 0
                ? options.color_scale_eighths
                : k2::colorScaleEighths(options.reconstructed_per_depth_pixel,
                                        k2::ColorModel(depth, color).colorPixelsPerDepthPixel())),
        color_model(std::make_shared<const k2::ColorModel>(depth, color, color_eighths / 8.0)) {}
  k2::DepthDecoder decoder;
  k2::Registration registration;
  CameraModel model;
  int color_eighths;                                  // the JPEG decode's scale
  std::shared_ptr<const k2::ColorModel> color_model;  // into the decoded colour
};

// One open device with its stream parsers. The parsers are declared first so
// that the device (and with it every callback) goes before them.
struct Kinect2Camera::Session {
  Session(ColorStreamParser::FrameHandler on_color, DepthStreamParser::FrameHandler on_depth,
          size_t color_transfer_bytes)
      : color(color_transfer_bytes, std::move(on_color)), depth(std::move(on_depth)) {}
  ColorStreamParser color;
  DepthStreamParser depth;
  Kinect2DeviceData data;
  std::unique_ptr<Kinect2Device> device;
};

Kinect2Camera::Kinect2Camera(Clock& clock, std::shared_ptr<UsbTransport> transport,
                             Kinect2CameraOptions options)
    : DepthCamera(clock, options.camera),
      transport_(std::move(transport)),
      options_(std::move(options)) {
  if (!transport_) {
    throw std::invalid_argument("Kinect2Camera: no USB transport");
  }
}

Kinect2Camera::~Kinect2Camera() {
  stop();
}

Kinect2CameraStats Kinect2Camera::kinect2Stats() const {
  const std::lock_guard lock(mutex_);
  return stats_;
}

std::optional<Kinect2DeviceData> Kinect2Camera::deviceData() const {
  const std::lock_guard lock(mutex_);
  return device_data_;
}

void Kinect2Camera::lose(const std::string& reason) {
  {
    const std::lock_guard lock(mutex_);
    if (lost_) {
      return;
    }
    lost_ = true;
    lost_reason_ = reason;
  }
  wake_.notify_all();
}

void Kinect2Camera::onTransferFailed(TransferStatus status, const std::string& what) {
  if (status == TransferStatus::Cancelled) {
    return;
  }
  if (status == TransferStatus::NoDevice) {
    {
      const std::lock_guard lock(mutex_);
      lost_gone_ = true;
    }
    lose(what + ": " + toString(status));
    return;
  }
  int errors = 0;
  {
    const std::lock_guard lock(mutex_);
    errors = ++consecutive_errors_;
  }
  if (errors >= options_.usb_errors_before_disconnect) {
    lose(what + ": " + std::to_string(errors) + " failed transfers in a row (" + toString(status) +
         ")");
  }
}

Result<std::unique_ptr<Kinect2Camera::Session>> Kinect2Camera::openSession() {
  Result<std::unique_ptr<UsbDevice>> usb = transport_->open(options_.serial);
  if (!usb) {
    return usb.error();
  }
  Result<std::unique_ptr<Kinect2Device>> device =
      Kinect2Device::open(std::move(usb).value(), options_.device);
  if (!device) {
    return device.error();
  }
  auto session = std::make_unique<Session>(
      [this](const ColorJpegFrame& f) {
        {
          const std::lock_guard lock(mutex_);
          ++stats_.color_frames;
          colors_.push_back(
              ColorJpeg{std::vector<uint8_t>(f.jpeg.begin(), f.jpeg.end()), f.footer.timestamp});
          while (colors_.size() > kColorsKept) {
            colors_.pop_front();
          }
        }
        wake_.notify_all();
      },
      [this](const RawDepthFrame& f) {
        {
          const std::lock_guard lock(mutex_);
          ++stats_.depth_frames;
          if (have_raw_) {
            ++stats_.depth_replaced;  // the worker is busy: newest wins
          }
          pending_raw_.assign(f.data.begin(), f.data.end());
          have_raw_ = true;
          raw_sequence_ = f.sequence;
          raw_timestamp_ = f.timestamp;
        }
        wake_.notify_all();
      },
      options_.device.color_transfer_bytes);
  Session* s = session.get();
  session->device = std::move(device).value();
  const std::string name = session->device->name();
  session->device->usb().setDisconnectHandler([this](const std::string& reason) {
    {
      const std::lock_guard lock(mutex_);
      lost_gone_ = true;
    }
    lose(reason);
  });
  TransferCallback on_color = [this, s, name](const CompletedTransfer& t) {
    if (t.status != TransferStatus::Completed) {
      s->color.reset();
      onTransferFailed(t.status, name + ": colour transfer");
      return;
    }
    s->color.addTransfer(t.data);
    const std::lock_guard lock(mutex_);
    consecutive_errors_ = 0;
    stats_.color_stream = s->color.stats();
  };
  TransferCallback on_depth = [this, s, name](const CompletedTransfer& t) {
    if (t.status != TransferStatus::Completed) {
      s->depth.addPacket({}, TransferStatus::Error);  // resynchronise
      onTransferFailed(t.status, name + ": depth transfer");
      return;
    }
    s->depth.addTransfer(t);
    const std::lock_guard lock(mutex_);
    consecutive_errors_ = 0;
    stats_.depth_stream = s->depth.stats();
  };
  Result<Kinect2DeviceData> data = session->device->start(std::move(on_color), std::move(on_depth));
  if (!data) {
    return data.error();
  }
  session->data = *data;
  Result<k2::DepthCameraParams> depth = k2::parseDepthCameraParams(data->depth_params);
  Result<k2::P0Tables> p0 = k2::parseP0Tables(data->p0_tables);
  Result<k2::ColorCameraParams> color = k2::parseColorCameraParams(data->color_params);
  for (const Error* e : {depth ? nullptr : &depth.error(), p0 ? nullptr : &p0.error(),
                         color ? nullptr : &color.error()}) {
    if (e != nullptr) {
      return e->within(name);
    }
  }
  auto decoding = std::make_shared<const Decoding>(*depth, *p0, *color, options_);
  if (const int unconverged = decoding->decoder.unconvergedPixels(); unconverged > 0) {
    log(logKinect2(), LogLevel::Warning,
        "{}: depth undistortion did not converge at {} pixels (their depth is approximate), "
        "ignoring",
        name, unconverged);
  }
  {
    const std::lock_guard lock(mutex_);
    decoding_ = std::move(decoding);
    device_data_ = *data;
  }
  wake_.notify_all();
  return session;
}

void Kinect2Camera::closeSession(std::unique_ptr<Session> session, bool gone) {
  if (!session) {
    return;
  }
  if (gone) {
    session->device->markGone();
  }
  session.reset();  // stops the streams: no callback runs after this
  const std::lock_guard lock(mutex_);
  ++generation_;
  decoding_.reset();
  have_raw_ = false;
  colors_.clear();
  consecutive_errors_ = 0;
}

Status Kinect2Camera::startDevice() {
  {
    const std::lock_guard lock(mutex_);
    lost_ = false;
    lost_gone_ = false;
    accepting_ = false;
    ++generation_;
  }
  Result<std::unique_ptr<Session>> session = openSession();
  if (!session) {
    const std::lock_guard lock(mutex_);
    decoding_.reset();
    return session.error();
  }
  session_ = std::move(session).value();
  {
    const std::lock_guard lock(mutex_);
    accepting_ = true;
  }
  worker_ = std::jthread([this](std::stop_token stop) { work(stop); });
  supervisor_ = std::jthread([this](std::stop_token stop) { supervise(stop); });
  return Ok{};
}

void Kinect2Camera::stopDevice() {
  for (std::jthread* t : {&supervisor_, &worker_}) {
    if (t->joinable()) {
      t->request_stop();
      wake_.notify_all();
      t->join();
    }
  }
  bool gone = false;
  {
    const std::lock_guard lock(mutex_);
    gone = lost_gone_;
    accepting_ = false;
  }
  closeSession(std::move(session_), gone);
}

void Kinect2Camera::supervise(const std::stop_token& stop) {
  for (;;) {
    std::string reason;
    bool gone = false;
    {
      std::unique_lock lock(mutex_);
      if (!wake_.wait(lock, stop, [&] { return lost_; }) || stop.stop_requested()) {
        return;
      }
      reason = lost_reason_;
      gone = lost_gone_;
      accepting_ = false;
    }
    closeSession(std::move(session_), gone);
    notifyDisconnected(reason);
    int64_t backoff_ms = options_.reconnect_min_ms;
    for (;;) {
      {
        std::unique_lock lock(mutex_);
        if (wake_.wait_for(lock, stop, std::chrono::milliseconds(backoff_ms),
                           [] { return false; }) ||
            stop.stop_requested()) {
          return;
        }
        lost_ = false;
        lost_gone_ = false;
      }
      Result<std::unique_ptr<Session>> session = openSession();
      if (session) {
        session_ = std::move(session).value();
        notifyReconnected();
        const std::lock_guard lock(mutex_);
        ++stats_.reconnects;
        accepting_ = true;
        break;
      }
      {
        const std::lock_guard lock(mutex_);
        stats_.last_open_error = session.error().message;
      }
      backoff_ms = std::min(backoff_ms * 2, options_.reconnect_max_ms);
    }
  }
}

void Kinect2Camera::work(const std::stop_token& stop) {
  ColorJpegDecoder jpeg;
  const int32_t tolerance_ticks =
      static_cast<int32_t>(options_.pairing_tolerance_ms * 1e6 / static_cast<double>(kNsPerTick));
  std::vector<uint8_t> raw;
  for (;;) {
    // Handed on with the frame (RgbdFrame::color_as_sent), so not reused.
    std::vector<uint8_t> color;
    std::shared_ptr<const Decoding> decoding;
    uint32_t sequence = 0;
    uint32_t timestamp = 0;
    uint64_t generation = 0;
    {
      std::unique_lock lock(mutex_);
      // A colour frame pairs when its timestamp is within the tolerance of
      // the depth frame's; older colour frames can never pair again.
      auto paired = [&]() -> bool {
        if (!have_raw_ || !decoding_) {
          return false;
        }
        while (!colors_.empty() &&
               static_cast<int32_t>(raw_timestamp_ - colors_.front().timestamp) > tolerance_ticks) {
          colors_.pop_front();
        }
        return !colors_.empty() &&
               std::abs(static_cast<int32_t>(colors_.front().timestamp - raw_timestamp_)) <=
                   tolerance_ticks;
      };
      // wait() returns the predicate, which may hold although stop was asked.
      if (!wake_.wait(lock, stop, paired) || stop.stop_requested()) {
        return;
      }
      raw.swap(pending_raw_);
      have_raw_ = false;
      color = std::move(colors_.front().bytes);
      colors_.pop_front();
      sequence = raw_sequence_;
      timestamp = raw_timestamp_;
      decoding = decoding_;
      generation = generation_;
    }
    Kinect2DecodeTimes times;
    times.sequence = sequence;
    int64_t t = clock().nowNs(), cpu = threadCpuNs();
    const auto lap = [&](int64_t& stage_ns, int64_t& stage_cpu_ns) {
      const int64_t now = clock().nowNs(), now_cpu = threadCpuNs();
      stage_ns = now - t;
      stage_cpu_ns = now_cpu - cpu;
      t = now;
      cpu = now_cpu;
    };
    Result<cv::Mat> bgr = jpeg.decode(color, decoding->color_eighths);
    lap(times.colour_ns, times.colour_cpu_ns);
    if (!bgr) {
      const std::lock_guard lock(mutex_);
      ++stats_.decode_errors;
      continue;
    }
    RgbdFrame frame;
    try {
      const k2::DecodedDepth depth = decoding->decoder.decode(raw);
      lap(times.depth_ns, times.depth_cpu_ns);
      decoding->registration.apply(depth.depth_mm, *bgr, frame.depth_mm, frame.color,
                                   &frame.fine_color_occluded);
      lap(times.register_ns, times.register_cpu_ns);
    } catch (const std::exception&) {
      const std::lock_guard lock(mutex_);
      ++stats_.decode_errors;
      continue;
    }
    frame.color_as_sent = std::make_shared<const std::vector<uint8_t>>(std::move(color));
    frame.camera = decoding->model;
    frame.fine_color = std::move(*bgr);
    frame.fine_color_projection = decoding->color_model;
    frame.sequence = sequence;
    frame.timestamp_ns = static_cast<int64_t>(timestamp) * kNsPerTick;
    {
      const std::lock_guard lock(mutex_);
      if (!accepting_ || generation != generation_) {
        continue;  // a frame of a session that has gone
      }
    }
    if (options_.on_decoded) {
      options_.on_decoded(times);
    }
    deliverFrame(std::move(frame));
  }
}

Result<std::unique_ptr<DepthCamera>> Kinect2Camera::create(const BackendContext& ctx) {
  SettingsReader reader(ctx);
  Kinect2CameraOptions options;
  double max_depth = options.decoder.max_depth_mm;
  int64_t stall_timeout_ms = options.camera.stall_timeout_ns / kNsPerMs;
  reader.text("serial", options.serial);
  reader.boolean("bilateral_filter", options.decoder.bilateral_filter);
  reader.boolean("edge_aware_filter", options.decoder.edge_aware_filter);
  reader.number("max_depth_mm", 600.0, 12000.0, max_depth);
  reader.number("pairing_tolerance_ms", 0.0, 100.0, options.pairing_tolerance_ms);
  reader.integer("stall_timeout_ms", int64_t{1}, int64_t{60'000}, stall_timeout_ms);
  std::string color_scale = "auto";
  reader.oneOf("color_scale", {"auto", "1/8", "2/8", "3/8", "4/8", "5/8", "6/8", "7/8", "8/8"},
               color_scale);
  options.color_scale_eighths = color_scale == "auto" ? 0 : color_scale[0] - '0';
  reader.number("reconstructed_per_depth_pixel", 0.1, 20.0, options.reconstructed_per_depth_pixel);
  if (Status status = reader.finish(); !status) {
    return status.error();
  }
  options.decoder.max_depth_mm = static_cast<float>(max_depth);
  options.camera.stall_timeout_ns = stall_timeout_ms * kNsPerMs;
  Result<std::shared_ptr<LibusbTransport>> transport = LibusbTransport::create();
  if (!transport) {
    return transport.error();
  }
  return std::unique_ptr<DepthCamera>(
      std::make_unique<Kinect2Camera>(ctx.clock, std::move(transport).value(), options));
}

std::vector<CameraInfo> probeKinect2(UsbTransport& transport) {
  std::vector<CameraInfo> found;
  for (const UsbDeviceInfo& info : transport.enumerate()) {
    CameraInfo c;
    c.backend = "kinect2";
    c.kind = "Kinect v2";
    c.id = info.serial;
    c.modes = {"depth 512x424@30", "colour 1920x1080@30 MJPEG"};
    c.problem = info.problem;
    if (c.problem.empty()) {
      Result<std::unique_ptr<UsbDevice>> usb = transport.open(info.serial);
      if (!usb) {
        c.problem = usb.error().message;
      } else if (Result<std::unique_ptr<Kinect2Device>> device =
                     Kinect2Device::open(std::move(usb).value());
                 !device) {
        c.problem = device.error().message;
      } else if (Result<std::string> firmware = (*device)->readFirmware(); !firmware) {
        c.problem = firmware.error().message;
      } else {
        c.firmware = *firmware;
      }
    }
    found.push_back(std::move(c));
  }
  return found;
}

void registerKinect2Backend() {
  registerCameraBackend("kinect2", &Kinect2Camera::create);
  registerCameraProbe("kinect2", []() -> std::vector<CameraInfo> {
    try {
      Result<std::shared_ptr<LibusbTransport>> transport = LibusbTransport::create();
      if (!transport) {
        CameraInfo c;
        c.backend = "kinect2";
        c.kind = "Kinect v2";
        c.problem = transport.error().message;
        return {c};
      }
      return probeKinect2(**transport);
    } catch (const std::exception& e) {
      CameraInfo c;
      c.backend = "kinect2";
      c.kind = "Kinect v2";
      c.problem = e.what();
      return {c};
    }
  });
}

}  // namespace lenslet::hal::kinect2
