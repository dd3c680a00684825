#include <algorithm>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <poll.h>
#include <toml++/toml.h>

#include "hal/backend_registry.h"
#include "hal/clock.h"
#include "hal/display.h"
#include "hal/kms/kms_backend.h"
#include "hal/kms/kms_display.h"
#include "hal/unique_fd.h"
#include "tests/support/fake_drm_device.h"
#include "tests/support/log_capture.h"

namespace lenslet::hal::kms {
namespace {

using lenslet::testing::LogCapture;
using testing::AtomicCommitCall;
using testing::FakeCardSpec;
using testing::FakeConnector;
using testing::FakeDrmCards;
using testing::FakeDrmDevice;
using testing::FakeDrmRecord;
using testing::fakeMode;
using testing::SetCrtcCall;
namespace fake = testing::fake_drm;

constexpr int kW = 50;  // 200 bytes a row; the fake's pitch is 320
constexpr int kH = 20;
const std::string kCard = "/dev/dri/card0";

std::vector<DrmModeInfo> panelModes() {
  return {fakeMode(32, 16, 60), fakeMode(kW, kH, 60, true), fakeMode(32, 16, 30)};
}

FakeCardSpec usualCard() {
  FakeCardSpec spec;
  spec.connectors = {{"DP-1", ConnectorStatus::Disconnected, {}},
                     {"HDMI-A-1", ConnectorStatus::Connected, panelModes()},
                     {"HDMI-A-2", ConnectorStatus::Connected, {fakeMode(32, 16, 60, true)}}};
  spec.crtc_count = 2;  // HDMI-A-2 can have a CRTC of its own
  return spec;
}

bool contains(const std::string& text, std::string_view part) {
  return text.find(part) != std::string::npos;
}

cv::Mat frame(int w, int h, uint8_t b, uint8_t g, uint8_t r) {
  return cv::Mat(h, w, CV_8UC3, cv::Scalar(b, g, r));
}

// A display over fake cards, its log lines captured.
struct Rig {
  Rig() { cards.add(kCard, usualCard()); }

  Result<std::unique_ptr<KmsDisplay>> open(KmsOptions options = {}) {
    return KmsDisplay::open(std::move(options), cards.cards());
  }
  std::unique_ptr<KmsDisplay> openOk(KmsOptions options = {}) {
    Result<std::unique_ptr<KmsDisplay>> display = open(std::move(options));
    EXPECT_TRUE(display.ok()) << display.error().message;
    return display ? std::move(*display) : nullptr;
  }
  FakeDrmDevice& device() { return *cards.device(kCard); }
  FakeDrmRecord& record() { return *cards.record(kCard); }
  bool logged(std::string_view part) const {
    const std::vector<std::string> lines = log.lines("kms");
    return std::any_of(lines.begin(), lines.end(),
                       [&](const std::string& l) { return contains(l, part); });
  }

  FakeDrmCards cards;
  LogCapture log;  // the lines of the category "kms"
};

uint64_t requestValue(const std::vector<AtomicProperty>& request, uint32_t object,
                      uint32_t property) {
  for (const AtomicProperty& p : request) {
    if (p.object_id == object && p.property_id == property) {
      return p.value;
    }
  }
  ADD_FAILURE() << "no property " << property << " of object " << object << " in the request";
  return ~uint64_t{0};
}

// ---------------------------------------------------------------- selection

TEST(HalKmsSelection, FirstConnectedConnectorAndItsPreferredMode) {
  Rig rig;
  std::unique_ptr<KmsDisplay> display = rig.openOk();
  ASSERT_TRUE(display);
  EXPECT_EQ(display->cardPath(), kCard);
  EXPECT_EQ(display->connectorName(), "HDMI-A-1");
  ASSERT_TRUE(display->currentMode().has_value());
  EXPECT_EQ(display->currentMode()->name, "50x20@60");
  const std::vector<DisplayMode> modes = display->modes();
  ASSERT_EQ(modes.size(), 3u);
  EXPECT_EQ(modes[0].name, "32x16@60");
  EXPECT_FALSE(modes[0].preferred);
  EXPECT_TRUE(modes[1].preferred);
  EXPECT_EQ(modes[2].name, "32x16@30");
  // Every connector and its modes are logged at info level, one line each.
  EXPECT_TRUE(rig.logged("<6>kms: /dev/dri/card0: DP-1 disconnected"))
      << rig.log.lines("kms").front();
  EXPECT_TRUE(rig.logged(
      "<6>kms: /dev/dri/card0: HDMI-A-1 connected, modes: 32x16@60, 50x20@60 (preferred), "
      "32x16@30"));
  EXPECT_TRUE(
      rig.logged("<6>kms: /dev/dri/card0: HDMI-A-2 connected, modes: 32x16@60 (preferred)"));
}

TEST(HalKmsSelection, ConnectorByNameAndConfiguredMode) {
  Rig rig;
  KmsOptions options;
  options.connector = "HDMI-A-1";
  options.mode = "32x16@30";
  std::unique_ptr<KmsDisplay> display = rig.openOk(options);
  ASSERT_TRUE(display);
  EXPECT_EQ(display->currentMode()->name, "32x16@30");
  EXPECT_EQ(rig.device().crtcState().mode->clock_khz, fakeMode(32, 16, 30).clock_khz);

  display.reset();
  options.connector = "HDMI-A-2";
  options.mode = "32x16";  // no rate: the preferred timing of that size
  display = rig.openOk(options);
  ASSERT_TRUE(display);
  EXPECT_EQ(display->connectorName(), "HDMI-A-2");
  EXPECT_EQ(display->currentMode()->name, "32x16@60");
}

TEST(HalKmsSelection, AConnectorWithoutACrtcGetsAFreeOneAndExitRestoresExactlyThat) {
  Rig rig;
  KmsOptions options;
  options.connector = "HDMI-A-2";  // the console is on HDMI-A-1, CRTC kCrtc
  std::unique_ptr<KmsDisplay> display = rig.openOk(options);
  ASSERT_TRUE(display);
  const uint32_t free_crtc = fake::kCrtc + 1;
  const FakeDrmRecord& rec = rig.record();
  ASSERT_FALSE(rec.commits.empty());
  EXPECT_EQ(requestValue(rec.commits.back().request, 11 + 2, fake::kConnectorCrtcId), free_crtc);
  EXPECT_EQ(rig.device().connectorCrtc(1), fake::kCrtc);  // HDMI-A-1 keeps its console
  EXPECT_EQ(rig.device().crtcState(fake::kCrtc).fb_id, fake::kConsoleFb);
  EXPECT_TRUE(rig.device().crtcState(free_crtc).mode.has_value());

  const std::shared_ptr<FakeDrmRecord> kept = rig.cards.record(kCard);
  display.reset();
  // The free CRTC goes off again; the console's CRTC is not touched.
  ASSERT_EQ(kept->set_crtcs.size(), 1u);
  const SetCrtcCall& restore = kept->set_crtcs.back();
  EXPECT_EQ(restore.crtc_id, free_crtc);
  EXPECT_EQ(restore.fb_id, 0u);
  EXPECT_TRUE(restore.connectors.empty());
  EXPECT_FALSE(restore.mode.has_value());
}

TEST(HalKmsSelection, NoFreeCrtcIsAnErrorNotTheOtherScreensCrtc) {
  Rig rig;
  FakeCardSpec spec = usualCard();
  spec.crtc_count = 1;
  rig.cards.add(kCard, spec);
  KmsOptions options;
  options.connector = "HDMI-A-2";
  Result<std::unique_ptr<KmsDisplay>> display = rig.open(options);
  ASSERT_FALSE(display.ok());
  EXPECT_TRUE(contains(display.error().message, "HDMI-A-2: no free CRTC"))
      << display.error().message;
  EXPECT_TRUE(rig.record().commits.empty());
  EXPECT_TRUE(rig.record().set_crtcs.empty());
}

TEST(HalKmsSelection, UnknownOrDisconnectedConnectorIsAnErrorListingThem) {
  Rig rig;
  KmsOptions options;
  options.connector = "DP-2";
  Result<std::unique_ptr<KmsDisplay>> display = rig.open(options);
  ASSERT_FALSE(display.ok());
  EXPECT_EQ(display.error().message,
            "kms: no card with a usable connector: /dev/dri/card0: no connector \"DP-2\"; "
            "connectors: DP-1 (disconnected), HDMI-A-1 (connected), HDMI-A-2 (connected)");
  options.card = kCard;  // a named card: its own message
  options.connector = "DP-1";
  display = rig.open(options);
  ASSERT_FALSE(display.ok());
  EXPECT_EQ(display.error().message, "/dev/dri/card0: connector DP-1 is disconnected");
}

TEST(HalKmsSelection, UnknownModeIsAnErrorListingTheOffered) {
  Rig rig;
  KmsOptions options;
  options.mode = "3840x2160@60";
  Result<std::unique_ptr<KmsDisplay>> display = rig.open(options);
  ASSERT_FALSE(display.ok());
  EXPECT_EQ(display.error().message,
            "/dev/dri/card0 HDMI-A-1: no mode 3840x2160@60; offered: 32x16@60, 50x20@60 "
            "(preferred), 32x16@30");
  // Nothing was set: the console was never disturbed.
  EXPECT_EQ(rig.record().find("atomicCommit"), -1);
  EXPECT_TRUE(rig.record().set_crtcs.empty());
}

TEST(HalKmsSelection, AutoCardSkipsCardsWithNothingConnected) {
  FakeDrmCards cards;
  FakeCardSpec dark;
  dark.connectors = {{"eDP-1", ConnectorStatus::Disconnected, {}}};
  cards.add("/dev/dri/card0", dark);
  cards.add("/dev/dri/card1", usualCard());
  KmsOptions options;
  const LogCapture quiet;
  Result<std::unique_ptr<KmsDisplay>> display = KmsDisplay::open(options, cards.cards());
  ASSERT_TRUE(display.ok()) << display.error().message;
  EXPECT_EQ((*display)->cardPath(), "/dev/dri/card1");
  EXPECT_EQ(cards.opened, (std::vector<std::string>{"/dev/dri/card0", "/dev/dri/card1"}));

  FakeDrmCards none;
  none.add("/dev/dri/card0", dark);
  Result<std::unique_ptr<KmsDisplay>> nothing = KmsDisplay::open(options, none.cards());
  ASSERT_FALSE(nothing.ok());
  EXPECT_EQ(nothing.error().message,
            "kms: no card with a usable connector: /dev/dri/card0: no connected connector with "
            "modes; connectors: eDP-1 (disconnected)");
}

TEST(HalKmsSelection, ParsesModeRequests) {
  const std::optional<ModeRequest> full = parseModeRequest("3840x2160@60");
  ASSERT_TRUE(full);
  EXPECT_EQ(full->width, 3840);
  EXPECT_EQ(full->height, 2160);
  EXPECT_DOUBLE_EQ(full->refresh_hz, 60.0);
  const std::optional<ModeRequest> ntsc = parseModeRequest("1920x1080@59.94");
  ASSERT_TRUE(ntsc);
  EXPECT_DOUBLE_EQ(ntsc->refresh_hz, 59.94);
  const std::optional<ModeRequest> size_only = parseModeRequest("1280x720");
  ASSERT_TRUE(size_only);
  EXPECT_EQ(size_only->refresh_hz, 0.0);
  for (const char* bad : {"", "4k", "3840x", "x2160", "3840x2160@", "3840x2160@60Hz", "0x2160@60",
                          "3840x2160@0", "3840*2160"}) {
    EXPECT_FALSE(parseModeRequest(bad)) << bad;
  }
}

// ---------------------------------------------------------------- commit paths

TEST(HalKmsCommit, AtomicTestOnlyBeforeTheBlockingModeset) {
  Rig rig;
  std::unique_ptr<KmsDisplay> display = rig.openOk();
  ASSERT_TRUE(display);
  EXPECT_TRUE(display->atomic());
  const FakeDrmRecord& rec = rig.record();
  const int universal = rec.find("setClientCap UNIVERSAL_PLANES");
  const int atomic = rec.find("setClientCap ATOMIC");
  const int test = rec.find("atomicCommit TEST_ONLY ALLOW_MODESET");
  ASSERT_GE(universal, 0);
  EXPECT_GT(atomic, universal);
  EXPECT_GT(test, atomic);
  // The real modeset: blocking (no NONBLOCK) and without a flip event.
  EXPECT_EQ(rec.find("atomicCommit ALLOW_MODESET"), test + 1);
  ASSERT_EQ(rec.commits.size(), 2u);
  EXPECT_EQ(rec.commits[0].request.size(), rec.commits[1].request.size());
  const std::vector<AtomicProperty>& req = rec.commits[1].request;
  EXPECT_EQ(requestValue(req, 11 + 1, fake::kConnectorCrtcId), fake::kCrtc);  // HDMI-A-1
  EXPECT_EQ(requestValue(req, fake::kCrtc, fake::kCrtcActive), 1u);
  // The primary plane (not the overlay listed before it) shows buffer 0.
  EXPECT_EQ(requestValue(req, fake::kPrimaryPlane, fake::kPlaneCrtcId), fake::kCrtc);
  EXPECT_EQ(requestValue(req, fake::kPrimaryPlane, fake::kPlaneFbId), 100u);
  EXPECT_EQ(rig.device().crtcState().mode->hdisplay, kW);
  EXPECT_EQ(rig.device().crtcState().fb_id, 100u);
  EXPECT_TRUE(rig.logged("<6>kms: /dev/dri/card0 HDMI-A-1: atomic modesetting"));
  EXPECT_EQ(rec.live_buffers, 3);
  EXPECT_EQ(rec.set_crtcs.size(), 0u);
}

TEST(HalKmsCommit, TheConsolesPrimaryPlaneIsUsedAndLeftoverPlanesAreSwitchedOff) {
  Rig rig;
  FakeCardSpec spec = usualCard();
  spec.console_on_second_primary = true;  // primary kConsolePlane scans the console out
  spec.overlay_left_on = true;            // and a previous master left the overlay on
  rig.cards.add(kCard, spec);
  std::unique_ptr<KmsDisplay> display = rig.openOk();
  ASSERT_TRUE(display);
  ASSERT_TRUE(display->atomic());
  const std::vector<AtomicProperty>& req = rig.record().commits.back().request;
  EXPECT_EQ(requestValue(req, fake::kConsolePlane, fake::kPlaneFbId), 100u);
  EXPECT_EQ(requestValue(req, fake::kConsolePlane, fake::kPlaneCrtcId), fake::kCrtc);
  EXPECT_EQ(requestValue(req, fake::kOverlayPlane, fake::kPlaneFbId), 0u);
  EXPECT_EQ(requestValue(req, fake::kOverlayPlane, fake::kPlaneCrtcId), 0u);
  EXPECT_TRUE(std::none_of(req.begin(), req.end(), [](const AtomicProperty& p) {
    return p.object_id == fake::kPrimaryPlane;
  }));
  EXPECT_EQ(rig.device().planeState(fake::kOverlayPlane).fb_id, 0u);
  EXPECT_TRUE(rig.logged("plane 40 was left on by a previous DRM master; switching it off"));
  // Frames go to the same plane.
  ASSERT_TRUE(display->present(frame(kW, kH, 1, 1, 1), 1).ok());
  EXPECT_EQ(rig.record().commits.back().request.front().object_id, fake::kConsolePlane);
}

TEST(HalKmsCommit, LegacyWhenTheDriverRefusesAtomic) {
  Rig rig;
  FakeCardSpec spec = usualCard();
  spec.atomic = false;
  rig.cards.add(kCard, spec);
  std::unique_ptr<KmsDisplay> display = rig.openOk();
  ASSERT_TRUE(display);
  EXPECT_FALSE(display->atomic());
  EXPECT_TRUE(
      rig.logged("legacy modesetting (atomic not used: /dev/dri/card0: setClientCap "
                 "ATOMIC: Operation not supported)"));
  ASSERT_EQ(rig.record().set_crtcs.size(), 1u);
  EXPECT_EQ(rig.record().set_crtcs[0].connectors, (std::vector<uint32_t>{12}));
  EXPECT_EQ(rig.record().set_crtcs[0].mode->hdisplay, kW);
  ASSERT_TRUE(display->present(frame(kW, kH, 1, 2, 3), 5).ok());
  EXPECT_GE(rig.record().find("pageFlip 5"), 0);
  EXPECT_TRUE(rig.record().commits.empty());
}

TEST(HalKmsCommit, LegacyWhenTheTestCommitFails) {
  Rig rig;
  FakeCardSpec spec = usualCard();
  spec.refuse_test_commit = true;
  rig.cards.add(kCard, spec);
  std::unique_ptr<KmsDisplay> display = rig.openOk();
  ASSERT_TRUE(display);
  EXPECT_FALSE(display->atomic());
  const FakeDrmRecord& rec = rig.record();
  const int refused = rec.find("atomicCommit TEST_ONLY ALLOW_MODESET failed");
  ASSERT_GE(refused, 0);
  EXPECT_GT(rec.find("setCrtc fb 100"), refused);
  EXPECT_EQ(rec.find("atomicCommit ALLOW_MODESET"), -1);  // no real atomic modeset
  EXPECT_TRUE(rig.logged("atomic test commit of 50x20@60 refused"));
  EXPECT_TRUE(rig.logged("falling back to legacy modesetting"));
  ASSERT_TRUE(display->present(frame(kW, kH, 1, 2, 3), 9).ok());
  EXPECT_GE(rec.find("pageFlip 9"), 0);
}

TEST(HalKmsCommit, ForceLegacyNeverAsksForAtomic) {
  Rig rig;
  KmsOptions options;
  options.force_legacy = true;
  std::unique_ptr<KmsDisplay> display = rig.openOk(options);
  ASSERT_TRUE(display);
  EXPECT_FALSE(display->atomic());
  EXPECT_EQ(rig.record().find("setClientCap ATOMIC"), -1);
  EXPECT_TRUE(rig.logged("legacy modesetting (atomic not used: force_legacy is set)"));
}

// ---------------------------------------------------------------- flips

// The flip pacing itself (one in flight, the newest queued frame wins) is
// HalDisplayConformance's, for every backend; here what KMS does for it.
TEST(HalKmsFlip, AFlipIsANonBlockingCommitOfTheOtherBufferAndTheQueuedOneFollowsTheEvent) {
  Rig rig;
  std::unique_ptr<KmsDisplay> display = rig.openOk();
  ASSERT_TRUE(display);
  const FakeDrmRecord& rec = rig.record();
  ASSERT_TRUE(display->present(frame(kW, kH, 10, 0, 0), 1).ok());
  ASSERT_EQ(rec.flips.size(), 1u);
  EXPECT_EQ(rec.flips[0].user_data, 1u);
  EXPECT_TRUE(rec.commits.back().flags.nonblock);
  EXPECT_TRUE(rec.commits.back().flags.page_flip_event);
  EXPECT_FALSE(rec.commits.back().flags.allow_modeset);
  EXPECT_NE(rec.flips[0].fb_id, 100u);  // not the buffer on screen

  for (uint64_t seq = 2; seq <= 4; ++seq) {
    ASSERT_TRUE(display->present(frame(kW, kH, static_cast<uint8_t>(10 * seq), 0, 0), seq).ok());
  }
  EXPECT_EQ(rec.flips.size(), 1u);  // nothing committed while the flip is in flight

  ASSERT_TRUE(rig.device().completeFlip(1'000'000));
  ASSERT_TRUE(display->takeFlip().has_value());
  // The queued frame went out with the flip event: only the newest, frame 4,
  // into the buffer that is not on screen.
  ASSERT_EQ(rec.flips.size(), 2u);
  EXPECT_EQ(rec.flips[1].user_data, 4u);
  EXPECT_EQ(rec.flips[1].bytes[0], 40);
  EXPECT_NE(rec.flips[1].fb_id, rec.flips[0].fb_id);
}

TEST(HalKmsFlip, ABgrPixelLandsAsXrgbAtItsPitchOffset) {
  Rig rig;
  std::unique_ptr<KmsDisplay> display = rig.openOk();
  ASSERT_TRUE(display);
  cv::Mat panel = frame(kW, kH, 10, 20, 30);
  panel.at<cv::Vec3b>(3, 7) = cv::Vec3b(1, 2, 3);  // B, G, R
  ASSERT_TRUE(display->present(panel, 1).ok());
  const testing::FlipCall& flip = rig.record().flips.at(0);
  ASSERT_GT(flip.pitch, static_cast<uint32_t>(kW * 4));
  // XRGB8888 is a little-endian 32-bit word: bytes B, G, R, X.
  const size_t at = 3 * size_t{flip.pitch} + 7 * 4;
  EXPECT_EQ(flip.bytes[at + 0], 1);
  EXPECT_EQ(flip.bytes[at + 1], 2);
  EXPECT_EQ(flip.bytes[at + 2], 3);
  const size_t row1 = flip.pitch;  // pixel (0, 1): the start of the second row
  EXPECT_EQ(flip.bytes[row1 + 0], 10);
  EXPECT_EQ(flip.bytes[row1 + 1], 20);
  EXPECT_EQ(flip.bytes[row1 + 2], 30);
  // Past each row's pixels the padding is untouched (still poison).
  EXPECT_EQ(flip.bytes[size_t{kW} * 4], fake::kPoison);
  EXPECT_EQ(flip.bytes[row1 - 1], fake::kPoison);
}

TEST(HalKmsFlip, EveryFrameIsWrittenInFullIntoPoisonedMemory) {
  Rig rig;
  std::unique_ptr<KmsDisplay> display = rig.openOk();
  ASSERT_TRUE(display);
  cv::RNG rng(7);
  std::vector<cv::Mat> frames;
  // Six frames: each of the three buffers is reused, after the fake poisoned it.
  for (uint64_t seq = 1; seq <= 6; ++seq) {
    cv::Mat panel(kH, kW, CV_8UC3);
    rng.fill(panel, cv::RNG::UNIFORM, 0, 256);
    frames.push_back(panel);
    ASSERT_TRUE(display->present(panel, seq).ok());
    ASSERT_TRUE(rig.device().completeFlip(static_cast<int64_t>(seq) * 1000));
    ASSERT_TRUE(display->takeFlip().has_value());
  }
  const std::vector<testing::FlipCall>& flips = rig.record().flips;
  ASSERT_EQ(flips.size(), 6u);
  std::vector<uint32_t> fbs;
  for (size_t i = 0; i < flips.size(); ++i) {
    fbs.push_back(flips[i].fb_id);
    for (int y = 0; y < kH; ++y) {
      for (int x = 0; x < kW; ++x) {
        const cv::Vec3b bgr = frames[i].at<cv::Vec3b>(y, x);
        const uint8_t* px = flips[i].bytes.data() + size_t(y) * flips[i].pitch + size_t(x) * 4;
        ASSERT_TRUE(px[0] == bgr[0] && px[1] == bgr[1] && px[2] == bgr[2])
            << "frame " << i + 1 << " pixel " << x << "," << y;
      }
    }
  }
  std::sort(fbs.begin(), fbs.end());
  EXPECT_EQ(std::unique(fbs.begin(), fbs.end()) - fbs.begin(), 3);  // all three buffers used
}

TEST(HalKmsFlip, AFailedFlipIsAnErrorAndTheNextPresentTriesAgain) {
  Rig rig;
  std::unique_ptr<KmsDisplay> display = rig.openOk();
  ASSERT_TRUE(display);
  ASSERT_TRUE(display->present(frame(kW, kH, 1, 1, 1), 1).ok());
  ASSERT_TRUE(rig.device().completeFlip(10));
  ASSERT_TRUE(display->takeFlip().has_value());
  ASSERT_TRUE(rig.device().dropMaster().ok());  // e.g. a VT switch took master away
  const Status lost = display->present(frame(kW, kH, 2, 2, 2), 2);
  ASSERT_FALSE(lost.ok());
  EXPECT_TRUE(contains(lost.error().message, "/dev/dri/card0 HDMI-A-1: flip to frame 2 failed"))
      << lost.error().message;
  EXPECT_EQ(display->stats().commit_failures, 1u);
  ASSERT_TRUE(rig.device().setMaster().ok());
  EXPECT_TRUE(display->present(frame(kW, kH, 3, 3, 3), 3).ok());
  EXPECT_EQ(rig.record().flips.back().user_data, 3u);
}

// ---------------------------------------------------------------- master

TEST(HalKmsFlip, AFlipWithoutAnEventIsGivenUpAndItsLateEventIsDrainedNotSpunOn) {
  Rig rig;
  FakeCardSpec spec = usualCard();
  spec.lose_flip_events = true;
  rig.cards.add(kCard, spec);
  int64_t now = 0;
  KmsOptions options;
  options.flip_timeout_ms = 500;
  options.now_ns = [&now] { return now; };
  std::unique_ptr<KmsDisplay> display = rig.openOk(options);
  ASSERT_TRUE(display);
  ASSERT_TRUE(display->present(frame(kW, kH, 1, 1, 1), 1).ok());
  EXPECT_TRUE(display->flipPending());
  now = 499'000'000;
  EXPECT_FALSE(display->takeFlip().has_value());
  EXPECT_TRUE(display->flipPending());  // not yet
  now = 500'000'000;
  EXPECT_FALSE(display->takeFlip().has_value());
  EXPECT_FALSE(display->flipPending());
  EXPECT_EQ(display->stats().flip_timeouts, 1u);
  EXPECT_TRUE(rig.logged("no flip event for frame 1 after 500 ms; giving it up"));

  // Its event comes after all: the fd is readable with nothing in flight.
  rig.device().deliverLateEvent(1);
  pollfd pfd{display->eventFd(), POLLIN, 0};
  ASSERT_EQ(::poll(&pfd, 1, 0), 1);
  EXPECT_FALSE(display->takeFlip().has_value());
  EXPECT_EQ(display->stats().stale_events, 1u);
  EXPECT_EQ(::poll(&pfd, 1, 0), 0);  // drained: a level-triggered loop would not spin

  // The next frame goes to a buffer that is not on screen (frame 1's is).
  ASSERT_TRUE(display->present(frame(kW, kH, 2, 2, 2), 2).ok());
  ASSERT_EQ(rig.record().flips.size(), 2u);
  EXPECT_NE(rig.record().flips[1].fb_id, rig.record().flips[0].fb_id);
  EXPECT_NE(rig.record().flips[1].fb_id, 100u);  // nor the modeset's black one, still mapped
}

TEST(HalKmsFlip, AFlipThatTimesOutLetsTheQueuedFrameGo) {
  Rig rig;
  FakeCardSpec spec = usualCard();
  spec.lose_flip_events = true;
  rig.cards.add(kCard, spec);
  int64_t now = 0;
  KmsOptions options;
  options.now_ns = [&now] { return now; };
  std::unique_ptr<KmsDisplay> display = rig.openOk(options);
  ASSERT_TRUE(display);
  ASSERT_TRUE(display->present(frame(kW, kH, 1, 1, 1), 1).ok());
  ASSERT_TRUE(display->present(frame(kW, kH, 2, 2, 2), 2).ok());  // queued behind it
  EXPECT_EQ(rig.record().flips.size(), 1u);
  now = 1'000'000'000;  // the default timeout, 1 s
  ASSERT_TRUE(display->present(frame(kW, kH, 3, 3, 3), 3).ok());
  // Frame 2 went out when frame 1 was given up; frame 3 waits behind it.
  ASSERT_EQ(rig.record().flips.size(), 2u);
  EXPECT_EQ(rig.record().flips[1].user_data, 2u);
  EXPECT_TRUE(display->frameQueued());
  EXPECT_EQ(display->stats().flip_timeouts, 1u);
  EXPECT_EQ(display->stats().commit_failures, 0u);
}

TEST(HalKmsMaster, HeldByAnotherProcessIsAClearRetryableError) {
  Rig rig;
  FakeCardSpec spec = usualCard();
  spec.master_elsewhere = true;
  rig.cards.add(kCard, spec);
  Result<std::unique_ptr<KmsDisplay>> display = rig.open();
  ASSERT_FALSE(display.ok());
  EXPECT_EQ(display.error().message,
            "/dev/dri/card0: another process holds DRM master (a desktop or another lensletd?); "
            "will retry");
  EXPECT_EQ(rig.record().find("atomicCommit"), -1);
  EXPECT_EQ(rig.record().find("setCrtc"), -1);
  EXPECT_EQ(rig.record().live_buffers, 0);
}

TEST(HalKmsMaster, LostToAnotherProcessSetModeSaysSoAndWorksOnceItIsBack) {
  Rig rig;
  std::unique_ptr<KmsDisplay> display = rig.openOk();
  ASSERT_TRUE(display);
  rig.device().masterTakenElsewhere(true);
  const Status refused = display->setMode(display->modes()[0]);
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.error().message,
            "/dev/dri/card0: another process holds DRM master (a desktop or another lensletd?); "
            "will retry");
  rig.device().masterTakenElsewhere(false);
  ASSERT_TRUE(display->setMode(display->modes()[0]).ok());
  EXPECT_EQ(display->currentMode()->name, "32x16@60");
  EXPECT_TRUE(rig.record().master);
}

// ---------------------------------------------------------------- hotplug

TEST(HalKmsHotplug, UnplugThenReplugSetsTheModeAfreshAndSaysRestoredOnce) {
  Rig rig;
  std::unique_ptr<KmsDisplay> display = rig.openOk();
  ASSERT_TRUE(display);
  ASSERT_TRUE(display->present(frame(kW, kH, 1, 1, 1), 1).ok());
  ASSERT_TRUE(rig.device().completeFlip(10));
  ASSERT_TRUE(display->takeFlip().has_value());
  EXPECT_EQ(display->checkLink(), DisplayLink::Connected);

  rig.device().unplug("HDMI-A-1");
  EXPECT_EQ(display->checkLink(), DisplayLink::Disconnected);
  // The CRTC was switched off (blocking, ACTIVE = 0, the plane detached) so the next modeset starts
  // clean.
  const AtomicCommitCall& off = rig.record().commits.back();
  EXPECT_TRUE(off.flags.allow_modeset);
  EXPECT_FALSE(off.flags.nonblock);
  EXPECT_EQ(requestValue(off.request, fake::kCrtc, fake::kCrtcActive), 0u);
  EXPECT_EQ(requestValue(off.request, fake::kPrimaryPlane, fake::kPlaneFbId), 0u);
  EXPECT_FALSE(rig.device().crtcState().mode.has_value());
  const size_t commits_when_off = rig.record().commits.size();
  const Status refused = display->present(frame(kW, kH, 2, 2, 2), 2);
  ASSERT_FALSE(refused.ok());
  EXPECT_TRUE(contains(refused.error().message, "panel disconnected")) << refused.error().message;
  EXPECT_EQ(display->checkLink(), DisplayLink::Disconnected);
  EXPECT_EQ(rig.record().commits.size(), commits_when_off);  // switched off once

  // Back, with other modes: the old one is gone, so the preferred one is set.
  const int probes = rig.device().probes();
  rig.device().replug("HDMI-A-1", {fakeMode(32, 16, 60, true)});
  const size_t before = rig.record().calls.size();
  EXPECT_EQ(display->checkLink(), DisplayLink::Restored);
  EXPECT_GT(rig.device().probes(), probes);
  const int test = rig.record().find("atomicCommit TEST_ONLY ALLOW_MODESET", before);
  ASSERT_GE(test, 0);
  EXPECT_EQ(rig.record().find("atomicCommit ALLOW_MODESET", before), test + 1);
  ASSERT_TRUE(display->currentMode().has_value());
  EXPECT_EQ(display->currentMode()->name, "32x16@60");
  EXPECT_EQ(rig.device().crtcState().mode->hdisplay, 32);
  EXPECT_EQ(display->checkLink(), DisplayLink::Connected);
  ASSERT_TRUE(display->present(frame(32, 16, 5, 6, 7), 3).ok());
  EXPECT_EQ(rig.record().flips.back().width, 32u);
}

TEST(HalKmsHotplug, UnplugWithAFlipInFlightWaitsForItsEventThenFailsTheQueuedFrame) {
  Rig rig;
  std::unique_ptr<KmsDisplay> display = rig.openOk();
  ASSERT_TRUE(display);
  ASSERT_TRUE(display->present(frame(kW, kH, 1, 1, 1), 1).ok());
  ASSERT_TRUE(display->present(frame(kW, kH, 2, 2, 2), 2).ok());  // queued
  rig.device().unplug("HDMI-A-1");
  const size_t commits = rig.record().commits.size();
  EXPECT_EQ(display->checkLink(), DisplayLink::Disconnected);
  EXPECT_EQ(rig.record().commits.size(), commits);  // not switched off under a pending flip

  ASSERT_TRUE(rig.device().completeFlip(99));
  const std::optional<FlipEvent> shown = display->takeFlip();
  ASSERT_TRUE(shown.has_value());
  EXPECT_EQ(shown->sequence, 1u);
  EXPECT_FALSE(shown->error.has_value());
  const std::optional<FlipEvent> dropped = display->takeFlip();
  ASSERT_TRUE(dropped.has_value());
  EXPECT_EQ(dropped->sequence, 2u);
  ASSERT_TRUE(dropped->error.has_value());
  EXPECT_TRUE(contains(dropped->error->message, "panel disconnected"));
  // Now nothing is in flight: the CRTC is off.
  EXPECT_EQ(rig.record().commits.size(), commits + 1);
  EXPECT_EQ(requestValue(rig.record().commits.back().request, fake::kCrtc, fake::kCrtcActive), 0u);
}

// ---------------------------------------------------------------- shutdown

TEST(HalKmsShutdown, DestructorRestoresTheSavedCrtcFreesBuffersAndDropsMaster) {
  Rig rig;
  std::unique_ptr<KmsDisplay> display = rig.openOk();
  ASSERT_TRUE(display);
  ASSERT_TRUE(display->present(frame(kW, kH, 1, 1, 1), 1).ok());
  ASSERT_TRUE(rig.device().completeFlip(10));
  ASSERT_TRUE(display->takeFlip().has_value());
  const std::shared_ptr<FakeDrmRecord> rec = rig.cards.record(kCard);
  EXPECT_TRUE(rec->master);
  const size_t before = rec->calls.size();
  display.reset();
  ASSERT_FALSE(rec->set_crtcs.empty());
  const SetCrtcCall& restore = rec->set_crtcs.back();
  EXPECT_EQ(restore.crtc_id, fake::kCrtc);
  EXPECT_EQ(restore.fb_id, fake::kConsoleFb);
  ASSERT_TRUE(restore.mode.has_value());
  // The fake's console showed the first mode of the first connected connector.
  EXPECT_EQ(restore.mode->hdisplay, panelModes()[0].hdisplay);
  EXPECT_EQ(restore.mode->clock_khz, panelModes()[0].clock_khz);
  // Restored before our framebuffers go (removing the one on screen would blank it).
  const int restored = rec->find("setCrtc fb 7", before);
  ASSERT_GE(restored, 0);
  EXPECT_GT(rec->find("removeFramebuffer", before), restored);
  EXPECT_EQ(rec->live_buffers, 0);
  EXPECT_EQ(rec->live_framebuffers, 0);
  EXPECT_EQ(rec->mapped, 0);
  EXPECT_GE(rec->find("dropMaster", before), 0);
  EXPECT_FALSE(rec->master);
  EXPECT_EQ(rec->device, nullptr);
}

// ---------------------------------------------------------------- settings and registry

toml::table parseToml(std::string_view text) {
  return toml::parse(text, std::string("unit.toml"));
}

TEST(HalKmsSettings, FactoryReadsItsTableStrictly) {
  FakeDrmCards cards;
  cards.add(kCard, usualCard());
  SimulatedClock clock;
  const toml::table good = parseToml(
      "[display.kms]\ncard = \"/dev/dri/card0\"\nconnector = \"HDMI-A-2\"\nmode = "
      "\"32x16@60\"\nforce_legacy = true\n");
  BackendContext ctx{clock, good["display"]["kms"].as_table(), "unit.toml", "display.kms", {}};
  Result<std::unique_ptr<Display>> display = KmsDisplay::create(ctx, cards.cards());
  ASSERT_TRUE(display.ok()) << display.error().message;
  EXPECT_EQ((*display)->currentMode()->name, "32x16@60");
  EXPECT_EQ(cards.record(kCard)->find("setClientCap ATOMIC"), -1);
  display = Result<std::unique_ptr<Display>>(Error::device("released"));

  const toml::table typo = parseToml("[display.kms]\nconector = \"HDMI-A-1\"\n");
  ctx.settings = typo["display"]["kms"].as_table();
  Result<std::unique_ptr<Display>> refused = KmsDisplay::create(ctx, cards.cards());
  ASSERT_FALSE(refused.ok());
  EXPECT_TRUE(contains(refused.error().message, "unit.toml:2")) << refused.error().message;
  EXPECT_TRUE(contains(refused.error().message, "display.kms.conector"));

  const toml::table bad_mode = parseToml("[display.kms]\nmode = \"4k\"\n");
  ctx.settings = bad_mode["display"]["kms"].as_table();
  refused = KmsDisplay::create(ctx, cards.cards());
  ASSERT_FALSE(refused.ok());
  EXPECT_TRUE(
      contains(refused.error().message, "display.kms.mode = \"4k\": must read WxH or WxH@R"))
      << refused.error().message;
}

TEST(HalKmsSettings, RegistersTheKmsDisplayBackend) {
  registerKmsBackend();
  registerKmsBackend();  // idempotent
  const std::vector<std::string> names = displayBackends();
  EXPECT_NE(std::find(names.begin(), names.end(), "kms"), names.end());
  // A bad key is refused before any device is touched.
  SimulatedClock clock;
  const toml::table typo = parseToml("[display.kms]\nforce_legacy = \"yes\"\n");
  const BackendContext ctx{
      clock, typo["display"]["kms"].as_table(), "unit.toml", "display.kms", {}};
  Result<std::unique_ptr<Display>> display = createDisplay("kms", ctx);
  ASSERT_FALSE(display.ok());
  EXPECT_TRUE(contains(display.error().message, "display.kms.force_legacy"))
      << display.error().message;
}

}  // namespace
}  // namespace lenslet::hal::kms
