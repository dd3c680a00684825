#include "hal/v4l2/v4l2_camera.h"

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <variant>
#include <vector>

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <poll.h>
#include <toml++/toml.h>

#include "hal/backend_registry.h"
#include "hal/clock.h"
#include "hal/depth_camera.h"
#include "hal/v4l2/frame_pairer.h"
#include "hal/v4l2/linux_v4l2_device.h"
#include "hal/v4l2/v4l2_backend.h"
#include "hal/v4l2/v4l2_negotiation.h"
#include "hal/v4l2/v4l2_pixels.h"
#include "tests/support/fake_v4l2_device.h"
#include "tests/support/log_capture.h"

namespace lenslet::hal::v4l2 {
namespace {

using test::FakeFormat;
using test::FakeV4l2Device;

constexpr uint32_t kW = 8;
constexpr uint32_t kH = 6;

// Built one by one: GCC 12 warns (falsely) on nested braced lists of strings.
FakeFormat fakeFormat(uint32_t code, const char* description, std::vector<FrameSizeRange> sizes) {
  FakeFormat f;
  f.desc.pixelformat = code;
  f.desc.description = description;
  f.sizes = std::move(sizes);
  return f;
}

std::unique_ptr<FakeV4l2Device> depthNode() {
  std::vector<FakeFormat> formats;
  formats.push_back(
      fakeFormat(kPixZ16, "16-bit Depth", {{8, 8, 1, 6, 6, 1}, {16, 16, 1, 12, 12, 1}}));
  formats.push_back(fakeFormat(kPixY16, "16-bit Greyscale", {{8, 8, 1, 6, 6, 1}}));
  return std::make_unique<FakeV4l2Device>("/dev/fake-depth", std::move(formats), "Fake depth");
}

std::unique_ptr<FakeV4l2Device> colorNode() {
  const std::vector<FrameSizeRange> any{{2, 64, 2, 2, 64, 2}};  // stepwise
  std::vector<FakeFormat> formats;
  formats.push_back(fakeFormat(kPixYuyv, "YUYV 4:2:2", any));
  formats.push_back(fakeFormat(kPixMjpeg, "Motion-JPEG", any));
  formats.push_back(fakeFormat(kPixRgb24, "24-bit RGB 8-8-8", any));
  return std::make_unique<FakeV4l2Device>("/dev/fake-color", std::move(formats), "Fake colour");
}

PixFormat packed(uint32_t pixelformat, uint32_t w, uint32_t h, uint32_t bpp) {
  return PixFormat{w, h, pixelformat, w * bpp, w * h * bpp};
}

// Z16 bytes for `format` (its stride) with every pixel `value`, except `set`.
std::vector<uint8_t> depthBytes(const PixFormat& format, uint16_t value) {
  std::vector<uint8_t> bytes(format.bytesperline * format.height, 0xee);  // padding
  for (uint32_t r = 0; r < format.height; ++r) {
    for (uint32_t c = 0; c < format.width; ++c) {
      bytes[r * format.bytesperline + 2 * c] = static_cast<uint8_t>(value & 0xff);
      bytes[r * format.bytesperline + 2 * c + 1] = static_cast<uint8_t>(value >> 8);
    }
  }
  return bytes;
}

std::vector<uint8_t> yuyvBytes(const PixFormat& format, uint8_t y, uint8_t u, uint8_t v) {
  std::vector<uint8_t> bytes(format.bytesperline * format.height, 0xee);
  for (uint32_t r = 0; r < format.height; ++r) {
    for (uint32_t c = 0; c < format.width; c += 2) {
      uint8_t* p = &bytes[r * format.bytesperline + 2 * c];
      p[0] = y;
      p[1] = u;
      p[2] = y;
      p[3] = v;
    }
  }
  return bytes;
}

CameraModel smallModel() {
  CameraModel model;
  model.depth = Intrinsics{static_cast<int>(kW), static_cast<int>(kH), 10, 10, 3.5, 2.5, {}};
  model.color = model.depth;
  return model;
}

V4l2CameraOptions smallOptions() {
  V4l2CameraOptions o;
  o.depth = FormatRequest{"depth", kPixZ16, kW, kH, 30.0};
  o.color = FormatRequest{"colour", kPixYuyv, kW, kH, 30.0};
  o.reconnect_first_ns = 2 * kNsPerMs;
  o.reconnect_max_ns = 10 * kNsPerMs;
  o.camera.stall_timeout_ns = 30 * kNsPerSecond;  // no stalls in these tests
  return o;
}

// The camera with its two fakes still reachable.
struct Rig {
  SteadyClock clock;
  FakeV4l2Device* depth = nullptr;
  FakeV4l2Device* color = nullptr;
  std::unique_ptr<V4l2Camera> camera;

  explicit Rig(V4l2CameraOptions options = smallOptions()) {
    auto d = depthNode();
    auto c = colorNode();
    depth = d.get();
    color = c.get();
    camera = std::make_unique<V4l2Camera>(clock, std::move(d), std::move(c), smallModel(),
                                          std::move(options));
  }
};

struct Seen {
  std::vector<std::string> log;
  std::vector<RgbdFrame> frames;
  std::vector<CameraStateChange> changes;
};

void drain(DepthCamera& camera, Seen& seen) {
  while (std::optional<CameraMessage> m = camera.take()) {
    if (auto* frame = std::get_if<RgbdFrame>(&*m)) {
      seen.log.push_back(std::string("F").append(std::to_string(frame->sequence)));
      seen.frames.push_back(*frame);
    } else {
      const auto& change = std::get<CameraStateChange>(*m);
      seen.log.push_back(toString(change.event));
      seen.changes.push_back(change);
    }
  }
}

// Follows the camera like the event loop until `done` (or 5 s: false).
bool waitUntil(DepthCamera& camera, Seen& seen, const std::function<bool()>& done) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(5);
  drain(camera, seen);
  while (!done()) {
    if (std::chrono::steady_clock::now() > deadline) {
      return false;
    }
    pollfd p{camera.eventFd(), POLLIN, 0};
    (void)::poll(&p, 1, 5);
    drain(camera, seen);
  }
  return true;
}

// Pushes one depth and one colour image and waits for the frame.
void pushPair(Rig& rig, Seen& seen, int64_t t_ns, uint16_t depth, uint8_t y) {
  const size_t before = seen.frames.size();
  ASSERT_TRUE(rig.depth->pushFrame(depthBytes(*rig.depth->currentFormat(), depth), t_ns));
  ASSERT_TRUE(rig.color->pushFrame(yuyvBytes(*rig.color->currentFormat(), y, 128, 128), t_ns));
  ASSERT_TRUE(waitUntil(*rig.camera, seen, [&] { return seen.frames.size() > before; }))
      << "no frame for t = " << t_ns;
}

// Until the camera's thread has dequeued every frame pushed so far: frames
// pushed one at a time are each taken (not skipped for a newer one).
void waitTaken(Rig& rig, Seen& seen) {
  ASSERT_TRUE(waitUntil(*rig.camera, seen, [&] {
    return rig.depth->filledNow() == 0 && rig.color->filledNow() == 0;
  })) << "a pushed frame was not dequeued";
}

// --- pixels ---------------------------------------------------------------

TEST(HalV4l2Pixels, Z16IsMillimetresTimesScaleAndSkipsRowPadding) {
  PixFormat f = packed(kPixZ16, 3, 2, 2);
  f.bytesperline = 8;  // 2 bytes of padding per row
  const std::vector<uint8_t> bytes{
      0x00, 0x00, 0xe8, 0x03, 0xff, 0xff, 0x77, 0x77,   // 0, 1000, 65535
      0x01, 0x00, 0xd2, 0x04, 0x10, 0x27, 0x77, 0x77};  // 1, 1234, 10000
  Result<cv::Mat> mm = depthToMillimetres(bytes.data(), bytes.size(), f, 1.0);
  ASSERT_TRUE(mm.ok()) << mm.error().message;
  ASSERT_EQ(mm->type(), CV_32FC1);
  EXPECT_FLOAT_EQ(mm->at<float>(0, 0), 0.0f);
  EXPECT_FLOAT_EQ(mm->at<float>(0, 1), 1000.0f);
  EXPECT_FLOAT_EQ(mm->at<float>(0, 2), 65535.0f);
  EXPECT_FLOAT_EQ(mm->at<float>(1, 0), 1.0f);
  EXPECT_FLOAT_EQ(mm->at<float>(1, 1), 1234.0f);
  Result<cv::Mat> scaled = depthToMillimetres(bytes.data(), bytes.size(), f, 0.125);
  ASSERT_TRUE(scaled.ok());
  EXPECT_FLOAT_EQ(scaled->at<float>(0, 1), 125.0f);
  EXPECT_FLOAT_EQ(scaled->at<float>(1, 2), 1250.0f);
  EXPECT_FLOAT_EQ(scaled->at<float>(0, 0), 0.0f);  // no depth stays no depth
}

TEST(HalV4l2Pixels, ShortBufferIsAnErrorNotARead) {
  const PixFormat f = packed(kPixZ16, 4, 4, 2);
  const std::vector<uint8_t> bytes(31, 0);  // 32 needed
  Result<cv::Mat> mm = depthToMillimetres(bytes.data(), bytes.size(), f, 1.0);
  ASSERT_FALSE(mm.ok());
  EXPECT_EQ(mm.error().message, "Z16 4x4 frame has 31 bytes, needs 32");
}

TEST(HalV4l2Pixels, YuyvToBgrOnKnownPixels) {
  // Four pixels: black and white share one U/V pair, then a saturated red pair.
  const PixFormat f = packed(kPixYuyv, 4, 1, 2);
  const std::vector<uint8_t> bytes{16, 128, 235, 128, 82, 90, 82, 240};
  Result<cv::Mat> bgr = colorToBgr(bytes.data(), bytes.size(), f);
  ASSERT_TRUE(bgr.ok()) << bgr.error().message;
  EXPECT_EQ(bgr->at<cv::Vec3b>(0, 0), cv::Vec3b(0, 0, 0));
  EXPECT_EQ(bgr->at<cv::Vec3b>(0, 1), cv::Vec3b(255, 255, 255));  // 1.164 * 219 = 254.9
  // Y 82, U 90, V 240: R = 76.8 + 1.596 * 112 -> 255, G = 76.8 + 14.9 - 91.1 = 0.66 -> 1,
  // B = 76.8 - 2.017 * 38 = 0.18 -> 0.
  EXPECT_EQ(bgr->at<cv::Vec3b>(0, 2), cv::Vec3b(0, 1, 255));
  EXPECT_EQ(bgr->at<cv::Vec3b>(0, 3), cv::Vec3b(0, 1, 255));
}

TEST(HalV4l2Pixels, Rgb24IsSwappedToBgrAndMjpegDecodes) {
  const PixFormat rgb = packed(kPixRgb24, 2, 1, 3);
  const std::vector<uint8_t> bytes{10, 20, 30, 200, 100, 0};
  Result<cv::Mat> bgr = colorToBgr(bytes.data(), bytes.size(), rgb);
  ASSERT_TRUE(bgr.ok());
  EXPECT_EQ(bgr->at<cv::Vec3b>(0, 0), cv::Vec3b(30, 20, 10));
  EXPECT_EQ(bgr->at<cv::Vec3b>(0, 1), cv::Vec3b(0, 100, 200));

  const cv::Mat solid(16, 8, CV_8UC3, cv::Scalar(40, 80, 160));
  std::vector<uint8_t> jpeg;
  ASSERT_TRUE(cv::imencode(".jpg", solid, jpeg, {cv::IMWRITE_JPEG_QUALITY, 100}));
  Result<cv::Mat> decoded = colorToBgr(jpeg.data(), jpeg.size(), PixFormat{8, 16, kPixMjpeg, 0, 0});
  ASSERT_TRUE(decoded.ok()) << decoded.error().message;
  EXPECT_LE(cv::norm(*decoded, solid, cv::NORM_INF), 3.0);
  Result<cv::Mat> wrong_size =
      colorToBgr(jpeg.data(), jpeg.size(), PixFormat{8, 8, kPixMjpeg, 0, 0});
  ASSERT_FALSE(wrong_size.ok());
  EXPECT_EQ(wrong_size.error().message, "MJPG frame decodes to 8x16, the format is 8x8");
  const std::vector<uint8_t> garbage(100, 0x42);
  EXPECT_FALSE(colorToBgr(garbage.data(), garbage.size(), PixFormat{8, 16, kPixMjpeg, 0, 0}).ok());
}

// --- negotiation ------------------------------------------------------------

TEST(HalV4l2Negotiation, ChoosesTheRequestedFormatAndRate) {
  auto node = depthNode();
  ASSERT_TRUE(node->open().ok());
  Result<PixFormat> f = negotiateFormat(*node, {"depth", kPixZ16, 16, 12, 15.0});
  ASSERT_TRUE(f.ok()) << f.error().message;
  EXPECT_EQ(f->pixelformat, kPixZ16);
  EXPECT_EQ(f->width, 16u);
  EXPECT_EQ(f->height, 12u);
  EXPECT_EQ(f->bytesperline, 16u * 2 + 8);  // the driver's stride is kept
  EXPECT_DOUBLE_EQ(node->frameRate(), 15.0);
  EXPECT_EQ(fourccName(kPixZ16), "Z16");
  EXPECT_EQ(fourccName(kPixYuyv), "YUYV");
}

TEST(HalV4l2Negotiation, ANodeWithoutSParmIsAcceptedAndAGrantedRateIsReadBack) {
  auto plain = depthNode();
  plain->refuseFrameRate();  // no V4L2_CAP_TIMEPERFRAME
  ASSERT_TRUE(plain->open().ok());
  Result<PixFormat> f = negotiateFormat(*plain, {"depth", kPixZ16, 16, 12, 30.0});
  ASSERT_TRUE(f.ok()) << f.error().message;
  EXPECT_FALSE(f->fps.has_value());

  auto slow = depthNode();
  slow->grantFrameRate(15.0);  // asked 30, the driver grants 15
  ASSERT_TRUE(slow->open().ok());
  Result<PixFormat> g = negotiateFormat(*slow, {"depth", kPixZ16, 16, 12, 30.0});
  ASSERT_TRUE(g.ok()) << g.error().message;
  ASSERT_TRUE(g->fps.has_value());
  EXPECT_DOUBLE_EQ(*g->fps, 15.0);
}

TEST(HalV4l2Negotiation, RefusesAMissingFormatListingWhatTheNodeOffers) {
  auto node = colorNode();
  ASSERT_TRUE(node->open().ok());
  Result<PixFormat> f = negotiateFormat(*node, {"depth", kPixZ16, 8, 6, 30.0});
  ASSERT_FALSE(f.ok());
  EXPECT_EQ(f.error().message,
            "/dev/fake-color: depth format Z16 is not offered; the node offers YUYV (YUYV 4:2:2), "
            "MJPG (Motion-JPEG), RGB3 (24-bit RGB 8-8-8)");
  EXPECT_FALSE(node->currentFormat().has_value());  // S_FMT was never tried
}

TEST(HalV4l2Negotiation, RefusesAMissingSizeListingTheSizes) {
  auto node = depthNode();
  ASSERT_TRUE(node->open().ok());
  Result<PixFormat> f = negotiateFormat(*node, {"depth", kPixZ16, 640, 480, 30.0});
  ASSERT_FALSE(f.ok());
  EXPECT_EQ(f.error().message,
            "/dev/fake-depth: depth Z16 640x480 is not offered; Z16 sizes: 8x6, 16x12");
  auto color = colorNode();
  ASSERT_TRUE(color->open().ok());
  EXPECT_TRUE(negotiateFormat(*color, {"colour", kPixYuyv, 62, 4, 30.0}).ok());   // in the range
  EXPECT_FALSE(negotiateFormat(*color, {"colour", kPixYuyv, 63, 4, 30.0}).ok());  // off the step
  EXPECT_FALSE(negotiateFormat(*color, {"colour", kPixYuyv, 66, 4, 30.0}).ok());  // past the max
}

TEST(HalV4l2Negotiation, RefusesADriverThatSetsAnotherFormatOrANonCaptureNode) {
  auto node = depthNode();
  ASSERT_TRUE(node->open().ok());
  node->forceDriverFormat(kPixYuyv);  // as vivid does for Z16
  Result<PixFormat> f = negotiateFormat(*node, {"depth", kPixZ16, 8, 6, 30.0});
  ASSERT_FALSE(f.ok());
  EXPECT_EQ(f.error().message,
            "/dev/fake-depth: VIDIOC_S_FMT: asked for Z16 8x6, the driver set YUYV 8x6");

  auto meta = depthNode();
  meta->setCaps(DeviceCaps{"uvcvideo", "Metadata", "usb-1", false, true});
  ASSERT_TRUE(meta->open().ok());
  Result<PixFormat> m = negotiateFormat(*meta, {"depth", kPixZ16, 8, 6, 30.0});
  ASSERT_FALSE(m.ok());
  EXPECT_EQ(m.error().message,
            "/dev/fake-depth: not a streaming video capture node (driver uvcvideo, card "
            "'Metadata'), cannot be the depth node");
}

TEST(HalV4l2Camera, StartRefusesAnUnfitNodeAndUndoesTheOtherOne) {
  V4l2CameraOptions o = smallOptions();
  o.color.pixelformat = kPixMjpeg;
  o.color.width = 7;  // odd: the colour node's range has step 2
  Rig rig(o);
  Status s = rig.camera->start();
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().message,
            "/dev/fake-color: colour MJPG 7x6 is not offered; MJPG sizes: 2x2 .. 64x64");
  EXPECT_FALSE(rig.camera->running());
  EXPECT_FALSE(rig.depth->isOpen());  // the depth node was started, then undone
  EXPECT_FALSE(rig.depth->streaming());
  EXPECT_EQ(rig.depth->opens(), 1);
}

// --- streaming ---------------------------------------------------------------

TEST(HalV4l2Camera, EveryDequeuedBufferIsQueuedAgain) {
  Rig rig;
  ASSERT_TRUE(rig.camera->start().ok());
  EXPECT_EQ(rig.depth->bufferCount(), V4l2Stream::kBufferCount);
  EXPECT_EQ(rig.depth->queuedNow(), 4u);
  Seen seen;
  constexpr int kFrames = 25;  // six times round the four buffers
  for (int k = 0; k < kFrames; ++k) {
    pushPair(rig, seen, (k + 1) * 33 * kNsPerMs, static_cast<uint16_t>(1000 + k), 128);
  }
  ASSERT_TRUE(waitUntil(*rig.camera, seen, [&] {
    return rig.depth->queuedNow() == 4 && rig.color->queuedNow() == 4;
  })) << "a buffer was not queued again";
  for (FakeV4l2Device* node : {rig.depth, rig.color}) {
    EXPECT_EQ(node->dequeuedTotal(), static_cast<uint64_t>(kFrames)) << node->path();
    EXPECT_EQ(node->requeuedTotal(), node->dequeuedTotal()) << node->path();
  }
  ASSERT_EQ(seen.frames.size(), static_cast<size_t>(kFrames));
  for (int k = 0; k < kFrames; ++k) {
    EXPECT_EQ(seen.frames[k].sequence, static_cast<uint64_t>(k));  // the driver's sequence
    EXPECT_EQ(seen.frames[k].timestamp_ns, (k + 1) * 33 * kNsPerMs);
    EXPECT_FLOAT_EQ(seen.frames[k].depth_mm.at<float>(5, 7), static_cast<float>(1000 + k));
  }
  EXPECT_EQ(rig.camera->stats().sequence_gaps, 0u);
  EXPECT_EQ(rig.camera->counts().paired, static_cast<uint64_t>(kFrames));
  rig.camera->stop();
  EXPECT_FALSE(rig.depth->isOpen());
  EXPECT_FALSE(rig.color->isOpen());
}

TEST(HalV4l2Stream, TakeNewestGivesTheNewestAndQueuesTheOlderOnesAgainUnread) {
  auto node = depthNode();
  V4l2Stream stream(*node, FormatRequest{"depth", kPixZ16, kW, kH, 30.0});
  ASSERT_TRUE(stream.start().ok());
  const PixFormat format = *node->currentFormat();
  for (uint16_t k = 1; k <= 3; ++k) {
    ASSERT_TRUE(node->pushFrame(depthBytes(format, k), k * 10 * kNsPerMs));
  }
  Result<std::optional<V4l2Stream::Held>> held = stream.takeNewest();
  ASSERT_TRUE(held.ok()) << held.error().message;
  ASSERT_TRUE(held->has_value());
  EXPECT_EQ((*held)->buffer.timestamp_ns, 30 * kNsPerMs);
  EXPECT_EQ((*held)->buffer.sequence, 2u);
  EXPECT_EQ((*held)->data[0], 3);  // the third frame's bytes, still in place
  EXPECT_EQ(stream.skipped(), 2u);
  EXPECT_EQ(node->queuedNow(), 3u);  // the never-filled one and the two older
  EXPECT_EQ(node->filledNow(), 0u);
  ASSERT_TRUE(stream.release(**held).ok());
  EXPECT_EQ(node->queuedNow(), 4u);
  Result<std::optional<V4l2Stream::Held>> none = stream.takeNewest();
  ASSERT_TRUE(none.ok());
  EXPECT_FALSE(none->has_value());
}

TEST(HalV4l2Camera, ADriverFasterThanTheReaderDoesNotStarveTheOtherNode) {
  // Every buffer queued is filled again at once, on both nodes (a CPU too
  // slow for the camera, as under an emulator): reading one node until it
  // runs dry would never end. Both are served, their newest buffers taken
  // in the same round, so they pair.
  Rig rig;
  PixFormat format = packed(kPixZ16, kW, kH, 2);  // as the fake will set it, before start()
  format.bytesperline += 8;
  rig.depth->refillOnQueue(depthBytes(format, 1234), 0, kNsPerMs);
  rig.color->refillOnQueue(yuyvBytes(format, 128, 128, 128), 0, kNsPerMs);
  ASSERT_TRUE(rig.camera->start().ok());
  Seen seen;
  ASSERT_TRUE(waitUntil(*rig.camera, seen, [&] { return seen.frames.size() >= 3; }))
      << "frames: " << seen.frames.size();
  rig.camera->stop();
  // Each round takes the newest of the four ready buffers of each node:
  // 3, 7, 11, ... ms on both (the consumer may see only some of them).
  for (const RgbdFrame& frame : seen.frames) {
    EXPECT_EQ(frame.timestamp_ns % (4 * kNsPerMs), 3 * kNsPerMs) << frame.timestamp_ns;
    EXPECT_FLOAT_EQ(frame.depth_mm.at<float>(0, 0), 1234.0f);
  }
  const V4l2Counts counts = rig.camera->counts();
  EXPECT_EQ(counts.unpaired_depth + counts.unpaired_color, 0u);
  EXPECT_GE(counts.skipped, 2 * 3 * seen.frames.size());  // three older buffers a node a round
  // The service's counters line carries them.
  const std::string line = rig.camera->backendCounters();
  EXPECT_NE(line.find(fmt::format("v4l2 {} paired", counts.paired)), std::string::npos) << line;
  EXPECT_NE(line.find(fmt::format("{} skipped (reader slow)", counts.skipped)), std::string::npos)
      << line;
}

TEST(HalV4l2Camera, FrameCarriesDepthInMillimetresBgrColourAndTheModel) {
  V4l2CameraOptions o = smallOptions();
  o.depth.pixelformat = kPixY16;
  o.depth_scale_mm = 0.25;  // e.g. a sensor in quarter millimetres
  Rig rig(o);
  ASSERT_TRUE(rig.camera->start().ok());
  Seen seen;
  ASSERT_TRUE(rig.depth->pushFrame(depthBytes(*rig.depth->currentFormat(), 4000), kNsPerSecond));
  ASSERT_TRUE(rig.color->pushFrame(yuyvBytes(*rig.color->currentFormat(), 82, 90, 240),
                                   kNsPerSecond + 3 * kNsPerMs));
  ASSERT_TRUE(waitUntil(*rig.camera, seen, [&] { return !seen.frames.empty(); }));
  EXPECT_EQ(seen.log, (std::vector<std::string>{"streaming", "F0"}));
  const RgbdFrame& f = seen.frames[0];
  ASSERT_EQ(f.depth_mm.size(), cv::Size(kW, kH));
  EXPECT_EQ(cv::countNonZero(f.depth_mm != 1000.0f), 0);  // 4000 * 0.25 everywhere
  ASSERT_EQ(f.color.type(), CV_8UC3);
  EXPECT_EQ(f.color.at<cv::Vec3b>(3, 4), cv::Vec3b(0, 1, 255));
  EXPECT_EQ(f.timestamp_ns, kNsPerSecond);  // the depth buffer's
  EXPECT_DOUBLE_EQ(f.camera.depth.fx, 10.0);
  EXPECT_EQ(f.camera.color.width, static_cast<int>(kW));
}

TEST(HalV4l2Camera, CopiedTimestampsAreReplacedByTheDequeueTime) {
  Rig rig;
  rig.depth->refuseFrameRate();  // a loopback node: no S_PARM either
  rig.color->refuseFrameRate();
  ASSERT_TRUE(rig.camera->start().ok());
  Seen seen;
  // Copied timestamps far apart (a loopback's output buffers): paired by
  // arrival, not by these values.
  const int64_t before = rig.clock.nowNs();
  ASSERT_TRUE(rig.depth->pushFrame(depthBytes(*rig.depth->currentFormat(), 1000), 5, false,
                                   TimestampClock::Copy));
  ASSERT_TRUE(rig.color->pushFrame(yuyvBytes(*rig.color->currentFormat(), 82, 90, 240),
                                   900 * kNsPerSecond, false, TimestampClock::Copy));
  ASSERT_TRUE(waitUntil(*rig.camera, seen, [&] { return !seen.frames.empty(); }));
  EXPECT_GE(seen.frames[0].timestamp_ns, before);
  EXPECT_LE(seen.frames[0].timestamp_ns, rig.clock.nowNs());
}

TEST(HalV4l2Camera, ItsWarningsGoToTheLoggerUnderV4l2) {
  const lenslet::testing::LogCapture log;
  Rig rig;
  rig.depth->refuseFrameRate();
  rig.color->grantFrameRate(15.0);
  ASSERT_TRUE(rig.camera->start().ok());
  EXPECT_EQ(log.lines("v4l2"),
            (std::vector<std::string>{
                "<4>v4l2: /dev/fake-depth: the driver sets no frame rate (no VIDIOC_S_PARM); "
                "frames come at its own pace",
                "<4>v4l2: /dev/fake-color: asked for 30.00 fps, the driver granted 15.00 fps"}));
  Seen seen;
  for (int k = 0; k < 2; ++k) {
    ASSERT_TRUE(rig.depth->pushFrame(depthBytes(*rig.depth->currentFormat(), 1000), 5, false,
                                     TimestampClock::Copy));
    ASSERT_TRUE(rig.color->pushFrame(yuyvBytes(*rig.color->currentFormat(), 82, 90, 240), 5, false,
                                     TimestampClock::Copy));
    ASSERT_TRUE(
        waitUntil(*rig.camera, seen, [&] { return seen.frames.size() > static_cast<size_t>(k); }));
  }
  rig.camera->stop();
  // Once per node, not once per frame (in the order the nodes' buffers came).
  std::vector<std::string> messages = log.messages("v4l2");
  ASSERT_EQ(messages.size(), 4u);
  std::sort(messages.begin() + 2, messages.end());
  EXPECT_EQ(messages[2].rfind("colour node: buffer timestamps are copied, not CLOCK_MONOTONIC", 0),
            0u)
      << messages[2];
  EXPECT_EQ(messages[3].rfind("depth node: buffer timestamps are copied, not CLOCK_MONOTONIC", 0),
            0u)
      << messages[3];
}

TEST(HalV4l2Camera, UnpairedDepthIsDroppedAndCounted) {
  Rig rig;
  ASSERT_TRUE(rig.camera->start().ok());
  Seen seen;
  pushPair(rig, seen, 100 * kNsPerMs, 500, 128);
  // Depth at 200 ms, colour at 260 ms (60 ms apart, tolerance 20): the depth
  // image can never be paired. Depth at 262 ms then pairs with that colour.
  ASSERT_TRUE(rig.depth->pushFrame(depthBytes(*rig.depth->currentFormat(), 600), 200 * kNsPerMs));
  ASSERT_TRUE(
      rig.color->pushFrame(yuyvBytes(*rig.color->currentFormat(), 128, 128, 128), 260 * kNsPerMs));
  waitTaken(rig, seen);
  ASSERT_TRUE(rig.depth->pushFrame(depthBytes(*rig.depth->currentFormat(), 700), 262 * kNsPerMs));
  ASSERT_TRUE(waitUntil(*rig.camera, seen, [&] { return seen.frames.size() == 2; }));
  EXPECT_EQ(seen.log, (std::vector<std::string>{"streaming", "F0", "F2"}));
  EXPECT_EQ(seen.frames[1].timestamp_ns, 262 * kNsPerMs);
  EXPECT_FLOAT_EQ(seen.frames[1].depth_mm.at<float>(0, 0), 700.0f);
  EXPECT_EQ(seen.frames[1].color.at<cv::Vec3b>(0, 0), cv::Vec3b(130, 130, 130));  // 1.164 * 112
  const V4l2Counts counts = rig.camera->counts();
  EXPECT_EQ(counts.paired, 2u);
  EXPECT_EQ(counts.unpaired_depth, 1u);
  EXPECT_EQ(counts.unpaired_color, 0u);
  // The dropped depth image is a gap in the depth sequence for the consumer.
  EXPECT_EQ(rig.camera->stats().sequence_gaps, 1u);
  EXPECT_EQ(rig.camera->stats().frames_missing, 1u);
}

TEST(HalV4l2Camera, BuffersTheDriverFlagsAsErroneousAreDroppedAndCounted) {
  Rig rig;
  ASSERT_TRUE(rig.camera->start().ok());
  Seen seen;
  ASSERT_TRUE(rig.depth->pushFrame(depthBytes(*rig.depth->currentFormat(), 800), 40 * kNsPerMs,
                                   /*error=*/true));
  waitTaken(rig, seen);
  ASSERT_TRUE(rig.depth->pushFrame({1, 2, 3}, 45 * kNsPerMs));  // far too short
  waitTaken(rig, seen);
  pushPair(rig, seen, 50 * kNsPerMs, 900, 128);
  EXPECT_EQ(seen.frames.size(), 1u);
  EXPECT_FLOAT_EQ(seen.frames[0].depth_mm.at<float>(0, 0), 900.0f);
  EXPECT_EQ(rig.camera->counts().corrupt, 2u);
  EXPECT_EQ(rig.depth->requeuedTotal(), 3u);  // corrupt buffers go back too
}

TEST(HalV4l2Camera, NodeThatDisappearsIsReportedThenReopened) {
  Rig rig;
  ASSERT_TRUE(rig.camera->start().ok());
  Seen seen;
  pushPair(rig, seen, 100 * kNsPerMs, 1000, 128);
  rig.depth->vanish();
  ASSERT_TRUE(waitUntil(*rig.camera, seen, [&] { return seen.changes.size() == 2; }));
  EXPECT_EQ(seen.changes[1].event, CameraEvent::Disconnected);
  EXPECT_EQ(seen.changes[1].reason, "/dev/fake-depth: VIDIOC_DQBUF: No such device");
  EXPECT_EQ(rig.camera->state(), CameraState::Disconnected);
  // Both nodes are let go while it is away, and reopening keeps failing.
  ASSERT_TRUE(
      waitUntil(*rig.camera, seen, [&] { return rig.camera->counts().reconnect_attempts >= 3; }));
  EXPECT_FALSE(rig.color->isOpen());
  EXPECT_FALSE(rig.color->pushFrame({0}, 0));
  rig.depth->reappear();
  ASSERT_TRUE(waitUntil(*rig.camera, seen, [&] { return seen.changes.size() == 3; }));
  EXPECT_EQ(seen.changes[2].event, CameraEvent::Reconnected);
  ASSERT_TRUE(rig.depth->streaming());
  ASSERT_TRUE(rig.color->streaming());
  pushPair(rig, seen, 900 * kNsPerMs, 1500, 128);
  EXPECT_EQ(seen.log, (std::vector<std::string>{"streaming", "F0", "disconnected", "reconnected",
                                                "streaming", "F0"}));
  EXPECT_FLOAT_EQ(seen.frames[1].depth_mm.at<float>(0, 0), 1500.0f);
  EXPECT_EQ(rig.depth->opens(), 2);
  EXPECT_EQ(rig.color->opens(), 2);
  EXPECT_EQ(rig.camera->stats().disconnects, 1u);
  EXPECT_EQ(rig.camera->stats().sequence_gaps, 0u);  // none counted across the reconnect
}

TEST(HalV4l2Camera, StopWhileReconnectingReturnsPromptly) {
  V4l2CameraOptions o = smallOptions();
  o.reconnect_first_ns = 10 * kNsPerSecond;  // stop() must not wait for the backoff
  o.reconnect_max_ns = o.reconnect_first_ns;
  Rig rig(o);
  ASSERT_TRUE(rig.camera->start().ok());
  Seen seen;
  rig.color->vanish();  // before any frame: no Streaming yet, Disconnected is the first message
  ASSERT_TRUE(waitUntil(*rig.camera, seen, [&] { return seen.changes.size() == 1; }));
  EXPECT_EQ(seen.changes[0].event, CameraEvent::Disconnected);
  EXPECT_EQ(seen.changes[0].reason, "/dev/fake-color: VIDIOC_DQBUF: No such device");
  const auto t0 = std::chrono::steady_clock::now();
  rig.camera->stop();
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(2));
  rig.color->reappear();
  seen = {};
  ASSERT_TRUE(rig.camera->start().ok());  // a second start streams again
  pushPair(rig, seen, kNsPerSecond, 1200, 128);
  EXPECT_EQ(seen.log, (std::vector<std::string>{"streaming", "F0"}));
}

// --- pairing rule --------------------------------------------------------------

CapturedImage at(int64_t t_ms, uint32_t sequence = 0) {
  return CapturedImage{cv::Mat(), t_ms * kNsPerMs, sequence};
}

TEST(HalV4l2Pairing, PairsByNearestTimestampWithinTolerance) {
  FramePairer pairer(20 * kNsPerMs);
  pairer.addColor(at(90));
  pairer.addColor(at(102));
  EXPECT_FALSE(pairer.next().has_value());  // no depth yet
  pairer.addDepth(at(100));
  std::optional<CapturedPair> p = pairer.next();
  ASSERT_TRUE(p.has_value());
  EXPECT_EQ(p->color.timestamp_ns, 102 * kNsPerMs);  // 2 ms beats 10 ms
  EXPECT_EQ(pairer.counts().unpaired_color, 1u);

  pairer.addDepth(at(130));
  pairer.addDepth(at(140));
  pairer.addColor(at(138));
  p = pairer.next();
  ASSERT_TRUE(p.has_value());
  EXPECT_EQ(p->depth.timestamp_ns, 140 * kNsPerMs);
  EXPECT_EQ(pairer.counts().unpaired_depth, 1u);
  EXPECT_EQ(pairer.counts().paired, 2u);
  EXPECT_FALSE(pairer.next().has_value());
}

TEST(HalV4l2Pairing, ToleranceIsInclusiveAndTooFarIsDropped) {
  FramePairer pairer(20 * kNsPerMs);
  pairer.addDepth(at(100));
  pairer.addColor(at(120));  // exactly the tolerance
  ASSERT_TRUE(pairer.next().has_value());
  pairer.addDepth(at(200));
  pairer.addColor(at(221));  // 1 ms too far: depth 200 can never pair
  EXPECT_FALSE(pairer.next().has_value());
  EXPECT_EQ(pairer.counts().unpaired_depth, 1u);
  EXPECT_EQ(pairer.waitingColor(), 1u);  // colour 221 waits for a later depth
  pairer.addDepth(at(300));              // now colour 221 is too old
  EXPECT_FALSE(pairer.next().has_value());
  EXPECT_EQ(pairer.counts().unpaired_color, 1u);
  EXPECT_EQ(pairer.waitingDepth(), 1u);
}

TEST(HalV4l2Pairing, ASilentNodeBoundsTheWaitingImages) {
  FramePairer pairer(20 * kNsPerMs, 4);
  for (int k = 0; k < 7; ++k) {
    pairer.addDepth(at(33 * k, static_cast<uint32_t>(k)));
  }
  EXPECT_EQ(pairer.waitingDepth(), 4u);
  EXPECT_EQ(pairer.counts().unpaired_depth, 3u);
  pairer.addColor(at(33 * 6 + 1));
  std::optional<CapturedPair> p = pairer.next();
  ASSERT_TRUE(p.has_value());
  EXPECT_EQ(p->depth.sequence, 6u);  // the three older waiting ones were too far
  EXPECT_EQ(pairer.counts().unpaired_depth, 6u);
}

// --- factory and probe -------------------------------------------------------------

toml::table parseToml(std::string_view text, std::string source) {
  return toml::parse(text, std::move(source));
}

Result<std::unique_ptr<DepthCamera>> createFrom(Clock& clock, const toml::table& root) {
  registerV4l2Backend();
  const BackendContext ctx{clock, root["camera"]["v4l2"].as_table(), "lenslet.toml", "camera.v4l2",
                           std::filesystem::path(LENSLET_SOURCE_DIR) / "config"};
  return createCamera("v4l2", ctx);
}

TEST(HalV4l2Backend, FactoryReadsItsSettingsStrictly) {
  SteadyClock clock;
  const toml::table good = parseToml(R"([camera.v4l2]
depth_device = "/dev/lenslet-test-no-such-depth"
color_device = "/dev/lenslet-test-no-such-color"
depth_format = "Y16"
color_format = "MJPG"
fps = 15
depth_scale_mm = 0.1
camera_file = "cameras/tum-fr3-office.toml"
pairing_tolerance_ms = 10
)",
                                     "lenslet.toml");
  Result<std::unique_ptr<DepthCamera>> made = createFrom(clock, good);
  ASSERT_TRUE(made.ok()) << made.error().message;
  // A node that is not there: start() fails naming it.
  Status started = (*made)->start();
  ASSERT_FALSE(started.ok());
  EXPECT_EQ(started.error().message,
            "/dev/lenslet-test-no-such-depth: open: No such file or directory");
  EXPECT_FALSE((*made)->running());

  const toml::table unknown =
      parseToml("[camera.v4l2]\ncamera_file = \"x.toml\"\nfsp = 30\n", "lenslet.toml");
  Result<std::unique_ptr<DepthCamera>> bad = createFrom(clock, unknown);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().message.find("camera.v4l2.fsp"), std::string::npos) << bad.error().message;

  const toml::table format = parseToml(
      "[camera.v4l2]\ncamera_file = \"cameras/tum-fr3-office.toml\"\ndepth_format = \"Z8\"\n",
      "lenslet.toml");
  Result<std::unique_ptr<DepthCamera>> bad_format = createFrom(clock, format);
  ASSERT_FALSE(bad_format.ok());
  EXPECT_NE(bad_format.error().message.find(
                "lenslet.toml:3:16: camera.v4l2.depth_format = \"Z8\": not a choice"),
            std::string::npos)
      << bad_format.error().message;

  const toml::table no_file = parseToml("[camera.v4l2]\nfps = 30\n", "lenslet.toml");
  Result<std::unique_ptr<DepthCamera>> missing = createFrom(clock, no_file);
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.error().message.find("needs camera_file"), std::string::npos);
}

TEST(HalV4l2Backend, CameraFileMustMatchTheNodeSizes) {
  SteadyClock clock;
  const toml::table t = parseToml(R"([camera.v4l2]
camera_file = "cameras/tum-fr3-office.toml"
depth_width = 320
depth_height = 240
)",
                                  "lenslet.toml");
  Result<std::unique_ptr<DepthCamera>> made = createFrom(clock, t);
  ASSERT_FALSE(made.ok());
  EXPECT_NE(made.error().message.find(
                "tum-fr3-office.toml: [depth] is 640x480, but camera.v4l2.depth_width x "
                "camera.v4l2.depth_height is 320x240"),
            std::string::npos)
      << made.error().message;
}

TEST(HalV4l2Backend, ProbeDescribesANodeByItsFormats) {
  auto depth = depthNode();
  const CameraInfo d = describeNode(*depth);
  EXPECT_EQ(d.backend, "v4l2");
  EXPECT_EQ(d.id, "/dev/fake-depth");
  EXPECT_EQ(d.kind, "V4L2 depth node (fake, Fake depth)");
  EXPECT_EQ(d.modes, (std::vector<std::string>{"depth Z16 8x6, 16x12", "depth Y16 8x6"}));
  EXPECT_EQ(d.problem, "");
  EXPECT_FALSE(depth->isOpen());  // the probe lets it go

  auto gone = colorNode();
  gone->vanish();
  const CameraInfo g = describeNode(*gone);
  EXPECT_EQ(g.problem, "/dev/fake-color: open: No such file or directory");
  registerV4l2Backend();
  const std::vector<std::string> names = cameraBackends();
  EXPECT_NE(std::find(names.begin(), names.end(), "v4l2"), names.end());
}

// The real device on a node that is not V4L2: every ioctl is refused by the
// kernel, and each error names the node, the ioctl and errno's text.
TEST(HalV4l2LinuxDevice, ErrorsNameTheNodeTheIoctlAndErrno) {
  LinuxV4l2Device null_node("/dev/null");
  ASSERT_TRUE(null_node.open().ok());
  EXPECT_TRUE(null_node.isOpen());
  EXPECT_GE(null_node.pollFd(), 0);
  Result<DeviceCaps> caps = null_node.queryCapabilities();
  ASSERT_FALSE(caps.ok());
  EXPECT_EQ(caps.error().message, "/dev/null: VIDIOC_QUERYCAP: Inappropriate ioctl for device");
  Result<PixFormat> set = null_node.setFormat(PixFormat{640, 480, kPixZ16, 0, 0});
  ASSERT_FALSE(set.ok());
  EXPECT_EQ(set.error().message, "/dev/null: VIDIOC_S_FMT: Inappropriate ioctl for device");
  Result<std::optional<DequeuedBuffer>> dq = null_node.dequeueBuffer();
  ASSERT_FALSE(dq.ok());
  EXPECT_EQ(dq.error().message, "/dev/null: VIDIOC_DQBUF: Inappropriate ioctl for device");
  null_node.close();
  EXPECT_FALSE(null_node.isOpen());
  EXPECT_EQ(null_node.pollFd(), -1);

  LinuxV4l2Device probe_null("/dev/null");
  const CameraInfo info = describeNode(probe_null);
  EXPECT_EQ(info.problem, "/dev/null: VIDIOC_QUERYCAP: Inappropriate ioctl for device");
  EXPECT_FALSE(probe_null.isOpen());

  LinuxV4l2Device missing("/dev/lenslet-test-no-such-node");
  Status opened = missing.open();
  ASSERT_FALSE(opened.ok());
  EXPECT_EQ(opened.error().message,
            "/dev/lenslet-test-no-such-node: open: No such file or directory");
}

}  // namespace
}  // namespace lenslet::hal::v4l2
