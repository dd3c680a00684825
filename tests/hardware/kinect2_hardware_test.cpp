// Brings up a real Kinect v2 over libusb and grabs a few frames. Exits 77
// (ctest's skip code) when no Kinect v2 is attached or USB is unavailable,
// 0 when frames arrived, 1 otherwise.

#include <chrono>
#include <cstdio>
#include <optional>
#include <thread>
#include <variant>

#include "hal/clock.h"
#include "hal/kinect2/kinect2_camera.h"
#include "hal/kinect2/libusb_transport.h"

namespace {

constexpr int kSkip = 77;
constexpr int kFramesWanted = 5;

}  // namespace

int main() {
  using namespace lenslet;
  namespace k2 = hal::kinect2;
  Result<std::shared_ptr<k2::LibusbTransport>> transport = k2::LibusbTransport::create();
  if (!transport) {
    std::printf("skip: %s\n", transport.error().message.c_str());
    return kSkip;
  }
  const std::vector<k2::UsbDeviceInfo> found = (*transport)->enumerate();
  if (found.empty()) {
    std::printf("skip: no Kinect v2 attached\n");
    return kSkip;
  }
  for (const k2::UsbDeviceInfo& info : found) {
    std::printf("found %s%s%s\n", k2::deviceName(info).c_str(), info.problem.empty() ? "" : ": ",
                info.problem.c_str());
  }
  if (!found.front().problem.empty()) {
    return 1;
  }
  hal::SteadyClock clock;
  k2::Kinect2Camera camera(clock, *transport);
  if (Status status = camera.start(); !status) {
    std::printf("start failed: %s\n", status.error().message.c_str());
    return 1;
  }
  if (const std::optional<k2::Kinect2DeviceData> data = camera.deviceData()) {
    std::printf("serial %s, firmware %s, status 0x%x\n", data->serial.c_str(),
                data->firmware.c_str(), data->status);
  }
  int frames = 0;
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (frames < kFramesWanted && std::chrono::steady_clock::now() < end) {
    std::optional<hal::CameraMessage> message = camera.take();
    if (!message) {
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
      continue;
    }
    if (const auto* frame = std::get_if<RgbdFrame>(&*message)) {
      ++frames;
      std::printf("frame %llu at %lld ns: depth %dx%d, colour %dx%d\n",
                  static_cast<unsigned long long>(frame->sequence),
                  static_cast<long long>(frame->timestamp_ns), frame->depth_mm.cols,
                  frame->depth_mm.rows, frame->color.cols, frame->color.rows);
    } else {
      const auto& change = std::get<hal::CameraStateChange>(*message);
      std::printf("%s %s\n", hal::toString(change.event), change.reason.c_str());
    }
  }
  const k2::Kinect2CameraStats stats = camera.kinect2Stats();
  camera.stop();
  std::printf(
      "depth frames %llu (incomplete %llu, lost packets %llu), colour frames %llu (corrupt %llu, "
      "short %llu)\n",
      static_cast<unsigned long long>(stats.depth_frames),
      static_cast<unsigned long long>(stats.depth_stream.incomplete_frames),
      static_cast<unsigned long long>(stats.depth_stream.lost_packets),
      static_cast<unsigned long long>(stats.color_frames),
      static_cast<unsigned long long>(stats.color_stream.corrupt_footers),
      static_cast<unsigned long long>(stats.color_stream.short_frames));
  return frames >= kFramesWanted ? 0 : 1;
}
