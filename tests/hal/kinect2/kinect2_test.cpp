// The Kinect v2 driver against the simulated device at the USB boundary:
// bring-up order and fields, command retries, stream reassembly and faults.

#include <algorithm>
#include <atomic>
#include <chrono>
#include <mutex>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "hal/clock.h"
#include "hal/kinect2/color_jpeg_decoder.h"
#include "hal/kinect2/color_stream_parser.h"
#include "hal/kinect2/command_protocol.h"
#include "hal/kinect2/depth_stream_parser.h"
#include "hal/kinect2/device_info.h"
#include "hal/kinect2/kinect2_camera.h"
#include "hal/kinect2/kinect2_device.h"
#include "pipeline/kinect2/device_params.h"
#include "pipeline/kinect2/registration.h"
#include "sim/kinect2_usb_double/kinect2_usb_double.h"
#include "tests/support/kinect2_usb_content.h"

namespace lenslet {
namespace {

namespace k2 = hal::kinect2;
using sim::kinect2_usb_double::Kinect2Content;
using sim::kinect2_usb_double::Kinect2Fault;
using sim::kinect2_usb_double::Kinect2FaultKind;
using sim::kinect2_usb_double::Kinect2UsbDouble;

k2::Kinect2DeviceOptions fastOptions() {
  k2::Kinect2DeviceOptions o;
  o.status_poll_ms = 1;
  o.depth_transfers = 4;
  o.color_transfers = 4;
  return o;
}

const Kinect2Content& content() {
  static const Kinect2Content c = test::kinect2TestContent(7);
  return c;
}

std::string joined(const std::vector<std::string>& lines) {
  std::string text;
  for (const std::string& l : lines) {
    text += l + "\n";
  }
  return text;
}

template <typename Pred>
bool waitFor(Pred pred, int timeout_ms = 20000) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
  while (!pred()) {
    if (std::chrono::steady_clock::now() > end) {
      return false;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return true;
}

std::unique_ptr<k2::Kinect2Device> openDevice(Kinect2UsbDouble& sim) {
  Result<std::unique_ptr<k2::UsbDevice>> usb = sim.open("");
  EXPECT_TRUE(usb.ok());
  Result<std::unique_ptr<k2::Kinect2Device>> device =
      k2::Kinect2Device::open(std::move(usb).value(), fastOptions());
  EXPECT_TRUE(device.ok()) << (device ? "" : device.error().message);
  return device ? std::move(device).value() : nullptr;
}

// Collects what the stream parsers emit on the device's event thread.
struct Collector {
  std::mutex mutex;
  std::vector<uint32_t> depth_sequences;
  std::vector<uint32_t> color_sequences;
  std::vector<uint8_t> last_raw;
  std::vector<uint8_t> last_jpeg;
  k2::DepthStreamParser depth{[this](const k2::RawDepthFrame& f) {
    const std::lock_guard lock(mutex);
    depth_sequences.push_back(f.sequence);
    last_raw.assign(f.data.begin(), f.data.end());
  }};
  k2::ColorStreamParser color{16384, [this](const k2::ColorJpegFrame& f) {
                                const std::lock_guard lock(mutex);
                                color_sequences.push_back(f.footer.sequence);
                                last_jpeg.assign(f.jpeg.begin(), f.jpeg.end());
                              }};
  size_t depthCount() {
    const std::lock_guard lock(mutex);
    return depth_sequences.size();
  }
  size_t colorCount() {
    const std::lock_guard lock(mutex);
    return color_sequences.size();
  }
  k2::TransferCallback depthCallback() {
    return [this](const k2::CompletedTransfer& t) {
      if (t.status == k2::TransferStatus::Completed) {
        depth.addTransfer(t);
      }
    };
  }
  k2::TransferCallback colorCallback() {
    return [this](const k2::CompletedTransfer& t) {
      if (t.status == k2::TransferStatus::Completed) {
        color.addTransfer(t.data);
      } else {
        color.reset();
      }
    };
  }
};

TEST(HalKinect2Protocol, RequestAndCompletionLayouts) {
  // READ_DATA_PAGE 3 with sequence 5: magic, sequence, max length, id, reserved, param.
  const std::vector<uint8_t> r = k2::encodeRequest(5, k2::readDataPageCommand(3));
  const std::vector<uint8_t> expected = {0x09, 0x20, 0x02, 0x06, 5, 0, 0, 0, 0x00, 0x00, 0x1C, 0x00,
                                         0x22, 0,    0,    0,    0, 0, 0, 0, 3,    0,    0,    0};
  EXPECT_EQ(r, expected);
  EXPECT_EQ(k2::encodeRequest(0, k2::setModeCommand(1, 0x00640064, 0, 0)).size(), 36u);
  EXPECT_EQ(k2::encodeRequest(0, k2::initStreamsCommand()).size(), 20u);
  const std::vector<uint8_t> c = k2::encodeCompletion(9);
  EXPECT_TRUE(k2::isCompletion(c));
  EXPECT_EQ(c[0], 0x00);
  EXPECT_EQ(c[1], 0xE0);
  EXPECT_EQ(c[2], 0x6F);
  EXPECT_EQ(c[3], 0x0A);
  EXPECT_FALSE(k2::isCompletion(std::span<const uint8_t>(c).first(15)));
}

TEST(HalKinect2Protocol, DeviceInfoParsing) {
  // "AB" in UTF-16LE then NUL; the serial keeps the low bytes.
  std::vector<uint8_t> serial(128, 0);
  serial[0] = 'A';
  serial[2] = 'B';
  serial[3] = 0x00;
  EXPECT_EQ(k2::parseSerial(serial).value(), "AB");
  EXPECT_FALSE(k2::parseSerial(std::span<const uint8_t>(serial).first(64)).ok());
  // Record 3 holds maj_min 0x00040003, revision 3912, build 0 -> "4.3.3912.0".
  std::vector<uint8_t> fw(512, 0);
  fw[48] = 0x03;
  fw[50] = 0x04;
  fw[52] = 0x48;  // 3912 = 0x0F48
  fw[53] = 0x0F;
  Result<std::vector<k2::FirmwareVersion>> records = k2::parseFirmwareVersions(fw);
  ASSERT_TRUE(records.ok());
  EXPECT_EQ(records->size(), 32u);
  EXPECT_EQ(k2::mainFirmwareVersion(*records).value(), "4.3.3912.0");
  EXPECT_TRUE(k2::statusReady(k2::parseStatus(std::vector<uint8_t>{0x03, 0x26, 0, 0}).value()));
  EXPECT_FALSE(k2::statusReady(0x400));
}

TEST(HalKinect2Device, BringUpInTheDocumentedOrder) {
  Kinect2UsbDouble sim(content());
  std::unique_ptr<k2::Kinect2Device> device = openDevice(sim);
  ASSERT_TRUE(device);
  Collector collector;
  Result<k2::Kinect2DeviceData> data =
      device->start(collector.colorCallback(), collector.depthCallback());
  ASSERT_TRUE(data.ok()) << data.error().message;
  EXPECT_EQ(data->serial, content().serial);
  EXPECT_EQ(data->firmware, "4.0.3912.0");
  EXPECT_EQ(data->firmware_records.front(), content().firmware.front());
  EXPECT_TRUE(data->ready);
  EXPECT_EQ(data->depth_params, content().depth_params);
  EXPECT_EQ(data->p0_tables, content().p0_tables);
  EXPECT_EQ(data->color_params, content().color_params);
  EXPECT_TRUE(waitFor([&] { return collector.depthCount() >= 1 && collector.colorCount() >= 1; }));
  device->stop();
  device->close();
  device.reset();
  EXPECT_TRUE(sim.violations().empty()) << joined(sim.violations());
  const std::vector<std::string> ops = sim.operations();
  // Two status polls (ready on the second), then streams only after streaming on.
  EXPECT_EQ(std::count(ops.begin(), ops.end(), "cmd 16 589824"), 3);
  const auto on = std::find(ops.begin(), ops.end(), "cmd 2b 1");
  EXPECT_LT(on - ops.begin(), std::find(ops.begin(), ops.end(), "stream 83") - ops.begin());
  EXPECT_EQ(ops.back(), "release 1");
}

TEST(HalKinect2Device, SimulatedDeviceRecordsViolations) {
  Kinect2UsbDouble sim(content());
  Result<std::unique_ptr<k2::UsbDevice>> usb = sim.open("");
  ASSERT_TRUE(usb.ok());
  k2::UsbDevice& d = **usb;
  ASSERT_TRUE(d.configuration().ok());
  ASSERT_TRUE(d.claimInterface(1).ok());  // out of order: 0 comes first
  ASSERT_EQ(sim.violations().size(), 1u);
  EXPECT_NE(sim.violations()[0].find("expected 'claim 0', got 'claim 1'"), std::string::npos);
  // A request with a wrong sequence and a wrong max_response_length.
  std::vector<uint8_t> request = k2::encodeRequest(4, k2::readFirmwareVersionsCommand());
  request[8] = 0x10;
  request[9] = 0x00;
  ASSERT_TRUE(d.bulkWrite(k2::kCommandOutEndpoint, request, 1000).ok());
  const std::string all = joined(sim.violations());
  EXPECT_NE(all.find("sequence 4, expected 0"), std::string::npos) << all;
  EXPECT_NE(all.find("max_response_length 16, expected 512"), std::string::npos) << all;
}

TEST(HalKinect2Device, CommandThatTimesOutOnceIsRetried) {
  Kinect2UsbDouble sim(content());
  sim.inject(
      Kinect2Fault{Kinect2FaultKind::CommandTimeoutOnce, 0, 0, k2::command_id::kReadHardwareInfo});
  std::unique_ptr<k2::Kinect2Device> device = openDevice(sim);
  ASSERT_TRUE(device);
  Result<k2::Kinect2DeviceData> data = device->start({}, {});
  ASSERT_TRUE(data.ok()) << data.error().message;
  EXPECT_EQ(device->commandRetries(), 1);
  const std::vector<std::string> ops = sim.operations();
  EXPECT_EQ(std::count(ops.begin(), ops.end(), "cmd 14 (no answer)"), 1);
  EXPECT_EQ(std::count(ops.begin(), ops.end(), "cmd 14"), 1);
  device.reset();
  EXPECT_TRUE(sim.violations().empty()) << joined(sim.violations());
}

TEST(HalKinect2Device, CommandThatAlwaysTimesOutIsReported) {
  Kinect2UsbDouble sim(content());
  sim.inject(
      Kinect2Fault{Kinect2FaultKind::CommandTimeoutAlways, 0, 0, k2::command_id::kReadDataPage});
  std::unique_ptr<k2::Kinect2Device> device = openDevice(sim);
  ASSERT_TRUE(device);
  Result<k2::Kinect2DeviceData> data = device->start({}, {});
  ASSERT_FALSE(data.ok());
  const std::string& m = data.error().message;
  EXPECT_NE(m.find("045e:02d8 serial 501185143042: command 0x22 READ_DATA_PAGE 1 (serial)"),
            std::string::npos)
      << m;
  EXPECT_NE(m.find("no answer after 3 attempts"), std::string::npos) << m;
  EXPECT_NE(m.find("bulk IN 0x81: timeout"), std::string::npos) << m;
  const std::vector<std::string> ops = sim.operations();
  EXPECT_EQ(std::count(ops.begin(), ops.end(), "cmd 22 1 (no answer)"), 3);
}

TEST(HalKinect2Streams, DepthReassembledByteExact) {
  Kinect2UsbDouble sim(content());
  std::unique_ptr<k2::Kinect2Device> device = openDevice(sim);
  ASSERT_TRUE(device);
  Collector collector;
  ASSERT_TRUE(device->start({}, collector.depthCallback()).ok());
  ASSERT_TRUE(waitFor([&] { return collector.depthCount() >= 2; }));
  device->stop();
  const std::lock_guard lock(collector.mutex);
  EXPECT_EQ(collector.depth_sequences[0], 0u);
  EXPECT_EQ(collector.depth_sequences[1], 1u);
  EXPECT_TRUE(collector.last_raw == content().raw_depth);
  EXPECT_EQ(collector.depth.stats().incomplete_frames, 0u);
  EXPECT_EQ(collector.depth.stats().bad_subimages, 0u);
}

TEST(HalKinect2Streams, LostIsoPacketDropsThatFrameOnly) {
  for (const int packet : {0, 40, 89}) {  // first, middle, the footer packet of subsequence 9
    Kinect2UsbDouble sim(content());
    sim.inject(Kinect2Fault{Kinect2FaultKind::DropIsoPacket, 1, packet, 0});
    std::unique_ptr<k2::Kinect2Device> device = openDevice(sim);
    ASSERT_TRUE(device);
    Collector collector;
    ASSERT_TRUE(device->start({}, collector.depthCallback()).ok());
    ASSERT_TRUE(waitFor([&] { return collector.depthCount() >= 3; }));
    device->stop();
    const std::lock_guard lock(collector.mutex);
    EXPECT_EQ(collector.depth_sequences[0], 0u) << packet;
    EXPECT_EQ(collector.depth_sequences[1], 2u) << packet;
    EXPECT_EQ(collector.depth_sequences[2], 3u) << packet;
    EXPECT_EQ(collector.depth.stats().incomplete_frames, 1u) << packet;
    EXPECT_EQ(collector.depth.stats().lost_packets, 1u) << packet;
    EXPECT_TRUE(collector.last_raw == content().raw_depth);
  }
}

TEST(HalKinect2Streams, DepthSubImageWithBadFooterIsRejected) {
  // Hand-made: one sub-image whose footer says length 1 instead of 298 496.
  std::vector<uint32_t> seen;
  k2::DepthStreamParser parser([&](const k2::RawDepthFrame& f) { seen.push_back(f.sequence); });
  const std::vector<uint8_t> data(k2::kDepthPacketBytes, 0x11);
  k2::DepthSubImageFooter footer;
  footer.length = 1;
  std::vector<uint8_t> last(k2::kDepthLastPacketBytes - k2::kSubImageFooterBytes, 0x22);
  const std::vector<uint8_t> fb = k2::encodeDepthFooter(footer);
  last.insert(last.end(), fb.begin(), fb.end());
  for (int i = 0; i < 8; ++i) {
    parser.addPacket(data, k2::TransferStatus::Completed);
  }
  parser.addPacket(last, k2::TransferStatus::Completed);
  EXPECT_EQ(parser.stats().bad_subimages, 1u);
  // More data than a sub-image without a footer where one belongs.
  for (int i = 0; i < 9; ++i) {
    parser.addPacket(data, k2::TransferStatus::Completed);
  }
  EXPECT_EQ(parser.stats().oversize, 1u);
  EXPECT_TRUE(seen.empty());
}

TEST(HalKinect2Streams, ColourFramesCarryTheJpeg) {
  Kinect2UsbDouble sim(content());
  std::unique_ptr<k2::Kinect2Device> device = openDevice(sim);
  ASSERT_TRUE(device);
  Collector collector;
  ASSERT_TRUE(device->start(collector.colorCallback(), {}).ok());
  ASSERT_TRUE(waitFor([&] { return collector.colorCount() >= 2; }));
  device->stop();
  const std::lock_guard lock(collector.mutex);
  EXPECT_TRUE(collector.last_jpeg == content().jpeg);
  EXPECT_EQ(collector.color_sequences[0], 0u);
  EXPECT_EQ(collector.color_sequences[1], 1u);
}

TEST(HalKinect2Streams, CorruptFooterAndShortTransferAreRejectedAndCounted) {
  for (const Kinect2FaultKind kind :
       {Kinect2FaultKind::CorruptColorFooter, Kinect2FaultKind::ShortColorTransfer}) {
    Kinect2UsbDouble sim(content());
    sim.inject(Kinect2Fault{kind, 1, 0, 0});
    std::unique_ptr<k2::Kinect2Device> device = openDevice(sim);
    ASSERT_TRUE(device);
    Collector collector;
    ASSERT_TRUE(device->start(collector.colorCallback(), {}).ok());
    ASSERT_TRUE(waitFor([&] { return collector.colorCount() >= 3; }));
    device->stop();
    const std::lock_guard lock(collector.mutex);
    // More frames may have come before stop(); the first three tell.
    ASSERT_GE(collector.color_sequences.size(), 3u);
    EXPECT_EQ(std::vector<uint32_t>(collector.color_sequences.begin(),
                                    collector.color_sequences.begin() + 3),
              (std::vector<uint32_t>{0, 2, 3}));
    if (kind == Kinect2FaultKind::CorruptColorFooter) {
      EXPECT_EQ(collector.color.stats().corrupt_footers, 1u);
      EXPECT_EQ(collector.color.stats().short_frames, 0u);
    } else {
      EXPECT_EQ(collector.color.stats().short_frames, 1u);
    }
    EXPECT_TRUE(collector.last_jpeg == content().jpeg);
  }
}

TEST(HalKinect2Streams, UnplugCompletesPoolsAndCallsTheHandler) {
  Kinect2UsbDouble sim(content());
  std::unique_ptr<k2::Kinect2Device> device = openDevice(sim);
  ASSERT_TRUE(device);
  std::atomic<int> no_device{0};
  std::atomic<bool> handled{false};
  std::string reason;
  device->usb().setDisconnectHandler([&](const std::string& r) {
    reason = r;
    handled = true;
  });
  ASSERT_TRUE(device
                  ->start({},
                          [&](const k2::CompletedTransfer& t) {
                            if (t.status == k2::TransferStatus::NoDevice) {
                              ++no_device;
                            }
                          })
                  .ok());
  ASSERT_TRUE(waitFor([&] { return sim.framesSent() >= 1; }));
  sim.unplug();
  ASSERT_TRUE(waitFor([&] { return handled.load(); }));
  EXPECT_EQ(no_device.load(), 1);
  EXPECT_NE(reason.find("unplugged"), std::string::npos);
  EXPECT_TRUE(sim.enumerate().empty());
  device->markGone();
  device.reset();
  sim.replug();
  EXPECT_EQ(sim.enumerate().size(), 1u);
}

TEST(HalKinect2Colour, JpegDecodedUnmirrored) {
  const cv::Mat scene = test::kinect2TestColour();
  k2::ColorJpegDecoder decoder;
  Result<cv::Mat> bgr = decoder.decode(content().jpeg);  // the device's mirrored JPEG
  ASSERT_TRUE(bgr.ok()) << bgr.error().message;
  ASSERT_EQ(bgr->cols, 1920);
  ASSERT_EQ(bgr->rows, 1080);
  cv::Mat diff;
  cv::absdiff(*bgr, scene, diff);
  EXPECT_LT(cv::mean(diff)[0] + cv::mean(diff)[1] + cv::mean(diff)[2], 3 * 3.0);
  // The left half is the dark-red-channel half of the scene (40 vs 200).
  EXPECT_LT(bgr->at<cv::Vec3b>(500, 100)[2], 80);
  EXPECT_GT(bgr->at<cv::Vec3b>(500, 1800)[2], 160);
  const std::vector<uint8_t> broken(content().jpeg.begin(), content().jpeg.begin() + 100);
  EXPECT_FALSE(decoder.decode(broken).ok());
}

// Takes messages until `until` holds for the list so far, or a timeout.
template <typename Until>
std::vector<hal::CameraMessage> takeUntil(hal::DepthCamera& camera, Until until,
                                          int timeout_ms = 30000) {
  std::vector<hal::CameraMessage> messages;
  const auto end = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
  while (!until(messages) && std::chrono::steady_clock::now() < end) {
    if (std::optional<hal::CameraMessage> m = camera.take()) {
      messages.push_back(std::move(*m));
    } else {
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
  }
  return messages;
}

size_t framesIn(const std::vector<hal::CameraMessage>& messages) {
  return static_cast<size_t>(std::count_if(messages.begin(), messages.end(), [](const auto& m) {
    return std::holds_alternative<RgbdFrame>(m);
  }));
}

std::vector<hal::CameraEvent> eventsIn(const std::vector<hal::CameraMessage>& messages) {
  std::vector<hal::CameraEvent> events;
  for (const hal::CameraMessage& m : messages) {
    if (const auto* change = std::get_if<hal::CameraStateChange>(&m)) {
      events.push_back(change->event);
    }
  }
  return events;
}

std::string describe(const k2::Kinect2CameraStats& s) {
  return "depth frames " + std::to_string(s.depth_frames) + ", colour frames " +
         std::to_string(s.color_frames) + ", replaced " + std::to_string(s.depth_replaced) +
         ", decode errors " + std::to_string(s.decode_errors) + ", incomplete depth " +
         std::to_string(s.depth_stream.incomplete_frames) + ", corrupt colour " +
         std::to_string(s.color_stream.corrupt_footers) + ", last open error '" +
         s.last_open_error + "'";
}

k2::Kinect2CameraOptions cameraOptions() {
  k2::Kinect2CameraOptions o;
  o.device = fastOptions();
  o.camera.stall_timeout_ns = 60 * hal::kNsPerSecond;  // no Stalled even under sanitizers
  o.reconnect_min_ms = 10;
  o.reconnect_max_ms = 40;
  return o;
}

const test::Kinect2Scene& scene() {
  static const test::Kinect2Scene s = test::kinect2TestScene();
  return s;
}

TEST(HalKinect2Camera, DeliversDecodedRegisteredFramesWithDeviceMetadata) {
  auto sim = std::make_shared<Kinect2UsbDouble>(scene().content);
  hal::SteadyClock clock;
  k2::Kinect2Camera camera(clock, sim, cameraOptions());
  ASSERT_TRUE(camera.start().ok());
  const std::vector<hal::CameraMessage> messages =
      takeUntil(camera, [](const auto& m) { return framesIn(m) >= 2; });
  const k2::Kinect2CameraStats stats = camera.kinect2Stats();
  camera.stop();
  ASSERT_GE(framesIn(messages), 2u) << describe(stats);
  ASSERT_EQ(eventsIn(messages).front(), hal::CameraEvent::Streaming);
  EXPECT_TRUE(sim->violations().empty()) << joined(sim->violations());
  ASSERT_TRUE(camera.deviceData().has_value());
  EXPECT_EQ(camera.deviceData()->serial, scene().content.serial);
  EXPECT_EQ(camera.deviceData()->firmware, "4.0.3912.0");

  // The expected output: the known map through the same undistortion.
  const kinect2::DepthCameraParams depth_params =
      kinect2::parseDepthCameraParams(scene().content.depth_params).value();
  const kinect2::Registration registration(
      depth_params, kinect2::parseColorCameraParams(scene().content.color_params).value());
  cv::Mat expected, expected_bgr;
  registration.apply(scene().depth_mm, test::kinect2TestColour(), expected, expected_bgr);

  uint64_t previous = 0;
  bool first = true;
  for (const hal::CameraMessage& m : messages) {
    const auto* frame = std::get_if<RgbdFrame>(&m);
    if (frame == nullptr) {
      continue;
    }
    ASSERT_EQ(frame->depth_mm.type(), CV_32FC1);
    ASSERT_EQ(frame->depth_mm.rows, 424);
    ASSERT_EQ(frame->depth_mm.cols, 512);
    ASSERT_EQ(frame->color.type(), CV_8UC3);
    ASSERT_EQ(frame->color.size(), frame->depth_mm.size());
    // The simulated device stamps frame k with 1000 + round(k * 266.667) ticks of 125 us.
    const int64_t ticks = 1000 + std::lround(static_cast<double>(frame->sequence) * 266.667);
    EXPECT_EQ(frame->timestamp_ns, ticks * 125'000);
    EXPECT_TRUE(first || frame->sequence > previous);
    first = false;
    previous = frame->sequence;
    EXPECT_DOUBLE_EQ(frame->camera.depth.fx, registration.cameraModel().depth.fx);

    int valid_expected = 0, valid_both = 0, within = 0;
    for (int y = 0; y < 424; ++y) {
      for (int x = 0; x < 512; ++x) {
        const float e = expected.at<float>(y, x);
        const float got = frame->depth_mm.at<float>(y, x);
        if (e <= 0) {
          continue;
        }
        ++valid_expected;
        if (got > 0) {
          ++valid_both;
          within += std::abs(got - e) <= 0.01f * e ? 1 : 0;
        }
      }
    }
    ASSERT_GT(valid_expected, 100000);
    EXPECT_GT(valid_both, valid_expected * 9 / 10);  // edges of the box may be filtered out
    EXPECT_EQ(within, valid_both);
    EXPECT_TRUE(frame->camera.colorRegisteredToDepth());

    // The colour registered to depth: the source scene through the same
    // mapping, to JPEG precision, where both have colour.
    double diff_sum = 0;
    int coloured = 0;
    for (int y = 0; y < 424; ++y) {
      for (int x = 0; x < 512; ++x) {
        const cv::Vec3b e = expected_bgr.at<cv::Vec3b>(y, x);
        const cv::Vec3b got = frame->color.at<cv::Vec3b>(y, x);
        if (e == cv::Vec3b() || got == cv::Vec3b()) {
          continue;
        }
        ++coloured;
        for (int c = 0; c < 3; ++c) {
          diff_sum += std::abs(int{e[c]} - int{got[c]});
        }
      }
    }
    ASSERT_GT(coloured, valid_both / 2);
    EXPECT_LT(diff_sum / (3.0 * coloured), 4.0);
  }
}

TEST(HalKinect2Camera, FramesCarryTheJpegTheDeviceSent) {
  auto sim = std::make_shared<Kinect2UsbDouble>(scene().content);
  hal::SteadyClock clock;
  k2::Kinect2Camera camera(clock, sim, cameraOptions());
  ASSERT_TRUE(camera.start().ok());
  const std::vector<hal::CameraMessage> messages =
      takeUntil(camera, [](const auto& m) { return framesIn(m) >= 2; });
  const k2::Kinect2CameraStats stats = camera.kinect2Stats();
  camera.stop();
  ASSERT_GE(framesIn(messages), 2u) << describe(stats);
  std::vector<const std::vector<uint8_t>*> buffers;
  for (const hal::CameraMessage& m : messages) {
    const auto* frame = std::get_if<RgbdFrame>(&m);
    if (frame == nullptr) {
      continue;
    }
    ASSERT_NE(frame->color_as_sent, nullptr) << "frame " << frame->sequence;
    // Byte for byte the JPEG of the colour stream, not a re-encoding of the
    // registered colour.
    EXPECT_TRUE(*frame->color_as_sent == scene().content.jpeg) << "frame " << frame->sequence;
    buffers.push_back(frame->color_as_sent.get());
  }
  // Each frame holds the JPEG paired with it, not one shared buffer that a
  // later frame could change.
  EXPECT_NE(buffers[0], buffers[1]);
}

TEST(HalKinect2Camera, UnplugReportsDisconnectedAndReplugResumes) {
  auto sim = std::make_shared<Kinect2UsbDouble>(content());
  k2::Kinect2CameraOptions options = cameraOptions();
  hal::SteadyClock clock;
  // Seeded pages do not make sense to the decoder, but they parse: frames
  // still flow, which is all this test needs.
  k2::Kinect2Camera camera(clock, sim, options);
  ASSERT_TRUE(camera.start().ok());
  std::vector<hal::CameraMessage> before =
      takeUntil(camera, [](const auto& m) { return framesIn(m) >= 1; });
  ASSERT_EQ(framesIn(before), 1u);
  sim->unplug();
  std::vector<hal::CameraMessage> during = takeUntil(camera, [](const auto& m) {
    const std::vector<hal::CameraEvent> e = eventsIn(m);
    return std::find(e.begin(), e.end(), hal::CameraEvent::Disconnected) != e.end();
  });
  std::string reason;
  for (const auto& m : during) {
    if (const auto* c = std::get_if<hal::CameraStateChange>(&m);
        c != nullptr && c->event == hal::CameraEvent::Disconnected) {
      reason = c->reason;
    }
  }
  EXPECT_NE(reason.find("045e:02d8 serial 501185143042"), std::string::npos) << reason;
  // Reopening fails while the device is away.
  EXPECT_TRUE(waitFor([&] { return !camera.kinect2Stats().last_open_error.empty(); }));
  EXPECT_EQ(camera.state(), hal::CameraState::Disconnected);
  EXPECT_NE(camera.kinect2Stats().last_open_error.find("no Kinect v2"), std::string::npos);
  sim->replug();
  std::vector<hal::CameraMessage> after =
      takeUntil(camera, [](const auto& m) { return framesIn(m) >= 1; });
  camera.stop();
  const std::vector<hal::CameraEvent> events = eventsIn(after);
  ASSERT_GE(events.size(), 2u);
  EXPECT_EQ(events[0], hal::CameraEvent::Reconnected);
  EXPECT_EQ(events[1], hal::CameraEvent::Streaming);
  EXPECT_EQ(framesIn(after), 1u);
  EXPECT_EQ(sim->opens(), 2);
  EXPECT_EQ(camera.kinect2Stats().reconnects, 1u);
  EXPECT_EQ(camera.stats().disconnects, 1u);
  EXPECT_TRUE(sim->violations().empty()) << joined(sim->violations());
}

TEST(HalKinect2Camera, RepeatedUsbErrorsReopenTheDevice) {
  auto sim = std::make_shared<Kinect2UsbDouble>(scene().content);
  sim->inject(Kinect2Fault{Kinect2FaultKind::FailDepthTransfers, 3, 0, 0});
  k2::Kinect2CameraOptions options = cameraOptions();
  options.usb_errors_before_disconnect = 5;  // a frame has 14 depth transfers
  hal::SteadyClock clock;
  k2::Kinect2Camera camera(clock, sim, options);
  ASSERT_TRUE(camera.start().ok());
  const std::vector<hal::CameraMessage> messages = takeUntil(camera, [](const auto& m) {
    const std::vector<hal::CameraEvent> e = eventsIn(m);
    const auto re = std::find(e.begin(), e.end(), hal::CameraEvent::Reconnected);
    return re != e.end() && framesIn(m) >= 1 &&
           std::holds_alternative<RgbdFrame>(m.back());  // a frame after the reconnect
  });
  camera.stop();
  std::string reason;
  for (const auto& m : messages) {
    if (const auto* c = std::get_if<hal::CameraStateChange>(&m);
        c != nullptr && c->event == hal::CameraEvent::Disconnected) {
      reason = c->reason;
    }
  }
  EXPECT_NE(reason.find("depth transfer: 5 failed transfers in a row (transfer error)"),
            std::string::npos)
      << reason;
  EXPECT_EQ(sim->opens(), 2);
  // The device was still there: it got the whole stop and close sequence.
  EXPECT_TRUE(sim->violations().empty()) << joined(sim->violations());
  const std::vector<std::string> ops = sim->operations();
  EXPECT_EQ(std::count(ops.begin(), ops.end(), "cmd 0a"), 2);
}

TEST(HalKinect2Camera, StartWithoutADeviceIsAnError) {
  auto sim = std::make_shared<Kinect2UsbDouble>(content());
  sim->unplug();
  hal::SteadyClock clock;
  k2::Kinect2Camera camera(clock, sim, cameraOptions());
  const Status status = camera.start();
  ASSERT_FALSE(status.ok());
  EXPECT_NE(status.error().message.find("no Kinect v2 attached"), std::string::npos);
  EXPECT_FALSE(camera.running());
}

TEST(HalKinect2Camera, ProbeListsSerialAndFirmware) {
  Kinect2UsbDouble sim(content());
  const std::vector<hal::CameraInfo> found = k2::probeKinect2(sim);
  ASSERT_EQ(found.size(), 1u);
  EXPECT_EQ(found[0].backend, "kinect2");
  EXPECT_EQ(found[0].id, "501185143042");
  EXPECT_EQ(found[0].firmware, "4.0.3912.0");
  EXPECT_TRUE(found[0].problem.empty()) << found[0].problem;
  EXPECT_TRUE(sim.violations().empty()) << joined(sim.violations());
  sim.unplug();
  EXPECT_TRUE(k2::probeKinect2(sim).empty());
}

TEST(HalKinect2Camera, RegistersTheBackendByName) {
  std::vector<std::string> names = hal::cameraBackends();
  if (std::find(names.begin(), names.end(), "kinect2") == names.end()) {
    k2::registerKinect2Backend();  // once per process (the registry refuses a second time)
    names = hal::cameraBackends();
  }
  EXPECT_NE(std::find(names.begin(), names.end(), "kinect2"), names.end());
  // The registered factory is this backend's: it reads [camera.kinect2] strictly.
  hal::SteadyClock clock;
  const toml::table table = toml::parse("bogus = 1");
  const hal::BackendContext ctx{clock, &table, "lenslet.toml", "camera.kinect2", {}};
  Result<std::unique_ptr<hal::DepthCamera>> made = hal::createCamera("kinect2", ctx);
  ASSERT_FALSE(made.ok());
  EXPECT_NE(made.error().message.find("camera.kinect2.bogus"), std::string::npos)
      << made.error().message;
}

TEST(HalKinect2Camera, SettingsAreReadStrictly) {
  hal::SteadyClock clock;
  for (const auto& [text, expected] :
       {std::pair{"serial = 5", "camera.kinect2.serial"},
        std::pair{"max_depth_mm = 100", "camera.kinect2.max_depth_mm"},
        std::pair{"pairing_tolerance_ms = 500", "camera.kinect2.pairing_tolerance_ms"},
        std::pair{"fps = 30", "camera.kinect2.fps"}}) {
    const toml::table table = toml::parse(text);
    const hal::BackendContext ctx{clock, &table, "lenslet.toml", "camera.kinect2", {}};
    Result<std::unique_ptr<hal::DepthCamera>> made = k2::Kinect2Camera::create(ctx);
    ASSERT_FALSE(made.ok()) << text;
    EXPECT_NE(made.error().message.find(expected), std::string::npos) << made.error().message;
  }
}

}  // namespace
}  // namespace lenslet
