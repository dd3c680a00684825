// Recording and replay (hal/replay): what is recorded comes back bit for bit,
// replay keeps the recorded pace on the injected clock, loops continue the
// sequences, and broken recordings are reported with the file and line.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <string_view>
#include <utility>
#include <variant>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <poll.h>
#include <toml++/toml.h>
#include <unistd.h>

#include "hal/backend_registry.h"
#include "hal/clock.h"
#include "hal/depth_camera.h"
#include "hal/replay/recording_reader.h"
#include "hal/replay/recording_writer.h"
#include "hal/replay/replay_backend.h"
#include "hal/replay/replay_camera.h"
#include "hal/unique_fd.h"
#include "pipeline/camera/camera_file.h"
#include "sim/hal/plane_generator.h"
#include "sim/hal/sim_camera.h"

namespace lenslet::hal::replay {
namespace {

namespace fs = std::filesystem;

constexpr int kWidth = 16;
constexpr int kHeight = 12;
constexpr int64_t kMs = kNsPerMs;

// A fresh folder per test, removed afterwards.
class HalReplay : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    root_ = fs::temp_directory_path() /
            ("lenslet_replay_" + std::to_string(::getpid()) + "_" + info->name());
    fs::remove_all(root_);
    fs::create_directories(root_);
  }
  void TearDown() override { fs::remove_all(root_); }

  fs::path root_;
};

CameraModel smallCamera() {
  CameraModel camera;
  camera.depth = Intrinsics{kWidth, kHeight, 12.5, 12.25, 7.75, 5.5, {0.1, -0.02, 0.001, 0, 0}};
  camera.color = camera.depth;
  return camera;
}

// Depth with sub-millimetre parts and holes, colour that differs per pixel
// and per frame.
RgbdFrame syntheticFrame(uint64_t sequence, int64_t timestamp_ns) {
  RgbdFrame frame;
  frame.camera = smallCamera();
  frame.sequence = sequence;
  frame.timestamp_ns = timestamp_ns;
  frame.depth_mm = cv::Mat(kHeight, kWidth, CV_32FC1);
  frame.color = cv::Mat(kHeight, kWidth, CV_8UC3);
  for (int y = 0; y < kHeight; ++y) {
    for (int x = 0; x < kWidth; ++x) {
      const bool hole = (x + y + static_cast<int>(sequence)) % 7 == 0;
      frame.depth_mm.at<float>(y, x) = hole ? 0.0f
                                            : 500.0f + 10.3f * static_cast<float>(x) +
                                                  0.37f * static_cast<float>(y) +
                                                  static_cast<float>(sequence);
      frame.color.at<cv::Vec3b>(y, x) =
          cv::Vec3b(static_cast<uint8_t>(x * 13 + sequence), static_cast<uint8_t>(y * 17),
                    static_cast<uint8_t>((x * y + 3 * sequence) & 0xff));
    }
  }
  return frame;
}

cv::Mat roundedMillimetres(const cv::Mat& depth_mm) {
  cv::Mat out(depth_mm.size(), CV_32FC1);
  for (int y = 0; y < depth_mm.rows; ++y) {
    for (int x = 0; x < depth_mm.cols; ++x) {
      out.at<float>(y, x) = static_cast<float>(std::lround(depth_mm.at<float>(y, x)));
    }
  }
  return out;
}

bool sameMat(const cv::Mat& a, const cv::Mat& b) {
  if (a.size() != b.size() || a.type() != b.type()) {
    return false;
  }
  cv::Mat diff;
  cv::absdiff(a, b, diff);
  return cv::countNonZero(diff.reshape(1)) == 0;
}

std::vector<uint8_t> fileBytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

void writeText(const fs::path& path, const std::string& text) {
  std::ofstream(path, std::ios::binary | std::ios::trunc) << text;
}

std::string readText(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

// Records synthetic frames with the given sequences and timestamps.
void recordSynthetic(const fs::path& folder, const std::vector<std::pair<uint64_t, int64_t>>& at) {
  Result<RecordingWriter> writer = RecordingWriter::create(folder);
  ASSERT_TRUE(writer.ok()) << writer.error().message;
  for (const auto& [sequence, ts] : at) {
    const Status s = writer->append(syntheticFrame(sequence, ts));
    ASSERT_TRUE(s.ok()) << s.error().message;
  }
}

std::unique_ptr<ReplayCamera> openReplay(Clock& clock, const fs::path& folder,
                                         ReplayOptions options = {}) {
  Result<RecordingReader> reader = RecordingReader::open(folder);
  EXPECT_TRUE(reader.ok()) << reader.error().message;
  if (!reader) {
    return nullptr;
  }
  return std::make_unique<ReplayCamera>(clock, std::move(reader).value(), options);
}

struct Seen {
  std::vector<RgbdFrame> frames;
  std::vector<CameraStateChange> changes;
};

void drain(DepthCamera& camera, Seen& seen) {
  while (std::optional<CameraMessage> m = camera.take()) {
    if (auto* frame = std::get_if<RgbdFrame>(&*m)) {
      seen.frames.push_back(*frame);
    } else {
      seen.changes.push_back(std::get<CameraStateChange>(*m));
    }
  }
}

// Steps a lockstep clock 1 ms at a time to t, taking what arrives.
void followTo(SimulatedClock& clock, DepthCamera& camera, Seen& seen, int64_t t) {
  while (clock.nowNs() < t) {
    clock.advanceTo(std::min(t, clock.nowNs() + kMs));
    if (isReadable(camera.eventFd())) {
      drain(camera, seen);
    }
  }
}

// A real-time consumer for the fast pace: polls the fd until `frames` frames
// or a state change other than Streaming arrived (or 5 s passed).
void takeFrames(DepthCamera& camera, Seen& seen, size_t frames) {
  const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(5);
  auto ended = [&] {
    return std::any_of(seen.changes.begin(), seen.changes.end(), [](const CameraStateChange& c) {
      return c.event != CameraEvent::Streaming;
    });
  };
  while (seen.frames.size() < frames && !ended() && std::chrono::steady_clock::now() < give_up) {
    pollfd p{camera.eventFd(), POLLIN, 0};
    if (::poll(&p, 1, 50) > 0) {
      drain(camera, seen);
    }
  }
}

// --- the camera file writer ---------------------------------------------------

TEST_F(HalReplay, CameraFileWriterRoundTripsEveryNumber) {
  CameraModel model = smallCamera();
  model.color = Intrinsics{
      1920, 1080, 1081.372, 1081.372, 959.5, 539.5, {0.0893, -0.2674, 1e-5, -3.3e-4, 0.1012}};
  // A rotation of 0.1 rad about y: orthonormal, not the identity.
  const double c = std::cos(0.1), s = std::sin(0.1);
  model.rotation = Mat3{{c, 0, s, 0, 1, 0, -s, 0, c}};
  model.translation_mm = {52.1, -0.3, 1.0 / 3.0};

  const fs::path path = root_ / "camera.toml";
  ASSERT_TRUE(writeCameraFile(path, model, "a \"quoted\" description").ok());
  Result<CameraModel> back = loadCameraFile(path);
  ASSERT_TRUE(back.ok()) << back.error().message;
  EXPECT_EQ(formatCameraFile(*back), formatCameraFile(model));
  EXPECT_EQ(back->color.fx, 1081.372);
  EXPECT_EQ(back->color.distortion[2], 1e-5);
  EXPECT_EQ(back->translation_mm.z, 1.0 / 3.0);
  for (int i = 0; i < 9; ++i) {
    EXPECT_EQ(back->rotation.m[i], model.rotation.m[i]) << i;
  }
  const toml::table text = toml::parse(readText(path), path.string());
  EXPECT_EQ(text["description"].value_or(std::string()), "a \"quoted\" description");
}

// --- writer and reader ----------------------------------------------------------

TEST_F(HalReplay, DepthIsStoredInWholeMillimetres) {
  RgbdFrame frame = syntheticFrame(0, 0);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float in[8] = {0.0f, 0.4f, 0.5f, 1.5f, 2.49f, -3.0f, nan, 70000.0f};
  const uint16_t expected[8] = {0, 0, 1, 2, 2, 0, 0, 65535};
  for (int x = 0; x < 8; ++x) {
    frame.depth_mm.at<float>(0, x) = in[x];
  }
  const fs::path folder = root_ / "rec";
  Result<RecordingWriter> writer = RecordingWriter::create(folder);
  ASSERT_TRUE(writer.ok()) << writer.error().message;
  ASSERT_TRUE(writer->append(frame).ok());

  const cv::Mat png = cv::imread((folder / "depth/000001.png").string(), cv::IMREAD_UNCHANGED);
  ASSERT_EQ(png.type(), CV_16UC1);
  for (int x = 0; x < 8; ++x) {
    EXPECT_EQ(png.at<uint16_t>(0, x), expected[x]) << "input " << in[x];
  }
  EXPECT_EQ(png.at<uint16_t>(1, 1), 511);  // 500 + 10.3 + 0.37 = 510.67 mm
}

TEST_F(HalReplay, SyntheticFramesComeBackExactly) {
  const fs::path folder = root_ / "rec";
  const std::vector<std::pair<uint64_t, int64_t>> at = {
      {7, 1000 * kMs}, {8, 1033 * kMs}, {10, 1100 * kMs}};
  recordSynthetic(folder, at);
  EXPECT_EQ(readText(folder / "frames.csv"),
            "index,sequence,timestamp_ns,depth,color,color_as_sent\n"
            "1,7,1000000000,depth/000001.png,color/000001.png,\n"
            "2,8,1033000000,depth/000002.png,color/000002.png,\n"
            "3,10,1100000000,depth/000003.png,color/000003.png,\n");
  EXPECT_FALSE(fs::exists(folder / "color_as_sent"));  // made only when a frame needs it

  Result<RecordingReader> reader = RecordingReader::open(folder);
  ASSERT_TRUE(reader.ok()) << reader.error().message;
  EXPECT_EQ(formatCameraFile(reader->camera()), formatCameraFile(smallCamera()));
  ASSERT_EQ(reader->size(), 3u);
  for (size_t i = 0; i < at.size(); ++i) {
    Result<RgbdFrame> frame = reader->load(i);
    ASSERT_TRUE(frame.ok()) << frame.error().message;
    const RgbdFrame original = syntheticFrame(at[i].first, at[i].second);
    EXPECT_EQ(frame->sequence, at[i].first);
    EXPECT_EQ(frame->timestamp_ns, at[i].second);
    EXPECT_TRUE(sameMat(frame->depth_mm, roundedMillimetres(original.depth_mm))) << i;
    EXPECT_FALSE(sameMat(frame->depth_mm, original.depth_mm)) << "the test needs sub-mm depth";
    EXPECT_TRUE(sameMat(frame->color, original.color)) << i;
    EXPECT_EQ(frame->color_as_sent, nullptr) << i;
  }
}

TEST_F(HalReplay, JpegColourIsKeptAsItCame) {
  const RgbdFrame frame = syntheticFrame(3, 5 * kMs);
  std::vector<uint8_t> jpeg;
  ASSERT_TRUE(cv::imencode(".jpg", frame.color, jpeg));
  const fs::path folder = root_ / "rec";
  Result<RecordingWriter> writer = RecordingWriter::create(folder);
  ASSERT_TRUE(writer.ok());
  ASSERT_TRUE(writer->append(frame, jpeg).ok());
  ASSERT_TRUE(writer->append(syntheticFrame(4, 6 * kMs)).ok());  // no JPEG: PNG

  EXPECT_EQ(fileBytes(folder / "color/000001.jpg"), jpeg);
  EXPECT_FALSE(fs::exists(folder / "color/000001.png"));
  EXPECT_TRUE(fs::exists(folder / "color/000002.png"));
  Result<RecordingReader> reader = RecordingReader::open(folder);
  ASSERT_TRUE(reader.ok()) << reader.error().message;
  EXPECT_EQ(reader->entries()[0].color_file, "color/000001.jpg");
  Result<RgbdFrame> back = reader->load(0);
  ASSERT_TRUE(back.ok()) << back.error().message;
  EXPECT_TRUE(sameMat(back->color, cv::imdecode(jpeg, cv::IMREAD_COLOR)));

  const std::vector<uint8_t> not_jpeg = {0x89, 'P', 'N', 'G'};
  const Status refused = writer->append(syntheticFrame(5, 7 * kMs), not_jpeg);
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.error().message.find("not a JPEG"), std::string::npos);
  EXPECT_EQ(writer->frameCount(), 2u);
}

// A JPEG that is not the frame's colour (as the Kinect v2's 1920x1080 JPEG is
// not its registered 512x424 colour), different per frame.
std::shared_ptr<const std::vector<uint8_t>> cameraJpeg(uint64_t sequence) {
  cv::Mat big(3 * kHeight, 2 * kWidth, CV_8UC3);
  for (int y = 0; y < big.rows; ++y) {
    for (int x = 0; x < big.cols; ++x) {
      big.at<cv::Vec3b>(y, x) =
          cv::Vec3b(static_cast<uint8_t>(x * 7 + sequence * 40), static_cast<uint8_t>(y * 5), 200);
    }
  }
  std::vector<uint8_t> jpeg;
  EXPECT_TRUE(cv::imencode(".jpg", big, jpeg));
  return std::make_shared<const std::vector<uint8_t>>(std::move(jpeg));
}

RgbdFrame frameWithColorAsSent(uint64_t sequence, int64_t timestamp_ns) {
  RgbdFrame frame = syntheticFrame(sequence, timestamp_ns);
  frame.color_as_sent = cameraJpeg(sequence);
  return frame;
}

// Every file of a recording folder, by relative path, with its bytes.
std::vector<std::pair<std::string, std::vector<uint8_t>>> folderFiles(const fs::path& folder) {
  std::vector<std::pair<std::string, std::vector<uint8_t>>> files;
  for (const fs::directory_entry& e : fs::recursive_directory_iterator(folder)) {
    if (e.is_regular_file()) {
      files.emplace_back(fs::relative(e.path(), folder).generic_string(), fileBytes(e.path()));
    }
  }
  std::sort(files.begin(), files.end());
  return files;
}

TEST_F(HalReplay, ColourAsSentIsKeptByteExactBesideTheColour) {
  const fs::path folder = root_ / "rec";
  Result<RecordingWriter> writer = RecordingWriter::create(folder);
  ASSERT_TRUE(writer.ok()) << writer.error().message;
  const RgbdFrame first = frameWithColorAsSent(3, 5 * kMs);
  const RgbdFrame second = syntheticFrame(4, 6 * kMs);  // without: an empty field
  const RgbdFrame third = frameWithColorAsSent(5, 7 * kMs);
  ASSERT_NE(*first.color_as_sent, *third.color_as_sent) << "the test needs distinct JPEGs";
  for (const RgbdFrame* f : {&first, &second, &third}) {
    const Status s = writer->append(*f);
    ASSERT_TRUE(s.ok()) << s.error().message;
  }
  EXPECT_EQ(writer->colorAsSentCount(), 2u);

  EXPECT_EQ(readText(folder / "frames.csv"),
            "index,sequence,timestamp_ns,depth,color,color_as_sent\n"
            "1,3,5000000,depth/000001.png,color/000001.png,color_as_sent/000001.jpg\n"
            "2,4,6000000,depth/000002.png,color/000002.png,\n"
            "3,5,7000000,depth/000003.png,color/000003.png,color_as_sent/000003.jpg\n");
  EXPECT_EQ(fileBytes(folder / "color_as_sent/000001.jpg"), *first.color_as_sent);
  EXPECT_EQ(fileBytes(folder / "color_as_sent/000003.jpg"), *third.color_as_sent);
  EXPECT_FALSE(fs::exists(folder / "color_as_sent/000002.jpg"));

  Result<RecordingReader> reader = RecordingReader::open(folder);
  ASSERT_TRUE(reader.ok()) << reader.error().message;
  ASSERT_EQ(reader->size(), 3u);
  size_t i = 0;
  for (const RgbdFrame* f : {&first, &second, &third}) {
    Result<RgbdFrame> back = reader->load(i++);
    ASSERT_TRUE(back.ok()) << back.error().message;
    EXPECT_TRUE(sameMat(back->color, f->color)) << i;  // the PNG colour is still exact
    if (f->color_as_sent) {
      ASSERT_NE(back->color_as_sent, nullptr) << i;
      EXPECT_EQ(*back->color_as_sent, *f->color_as_sent) << i;
    } else {
      EXPECT_EQ(back->color_as_sent, nullptr) << i;
    }
  }

  // A color_as_sent that is not a JPEG is refused, and nothing is listed.
  RgbdFrame png_as_sent = syntheticFrame(6, 8 * kMs);
  png_as_sent.color_as_sent =
      std::make_shared<const std::vector<uint8_t>>(std::vector<uint8_t>{0x89, 'P', 'N', 'G'});
  const Status refused = writer->append(png_as_sent);
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.error().message.find("color_as_sent is not a JPEG"), std::string::npos)
      << refused.error().message;
  EXPECT_EQ(writer->frameCount(), 3u);

  // A listed file that has gone is an error at its frame, naming file and line.
  fs::remove(folder / "color_as_sent/000003.jpg");
  Result<RgbdFrame> gone = reader->load(2);
  ASSERT_FALSE(gone.ok());
  EXPECT_EQ(gone.error().message.rfind((folder / "frames.csv").string() + ":4: ", 0), 0u)
      << gone.error().message;
  EXPECT_NE(gone.error().message.find((folder / "color_as_sent/000003.jpg").string()),
            std::string::npos)
      << gone.error().message;
}

TEST_F(HalReplay, AFramesCsvWithoutTheColorAsSentColumnStillReads) {
  const fs::path folder = root_ / "rec";
  recordSynthetic(folder, {{0, 0}, {1, 10 * kMs}});
  // As recordings were written before the column existed.
  writeText(folder / "frames.csv",
            "index,sequence,timestamp_ns,depth,color\n"
            "1,0,0,depth/000001.png,color/000001.png\n"
            "2,1,10000000,depth/000002.png,\n");
  Result<RecordingReader> reader = RecordingReader::open(folder);
  ASSERT_TRUE(reader.ok()) << reader.error().message;
  ASSERT_EQ(reader->size(), 2u);
  EXPECT_EQ(reader->entries()[0].color_file, "color/000001.png");
  EXPECT_EQ(reader->entries()[1].color_file, "");
  Result<RgbdFrame> first = reader->load(0);
  ASSERT_TRUE(first.ok()) << first.error().message;
  EXPECT_TRUE(sameMat(first->color, syntheticFrame(0, 0).color));
  EXPECT_EQ(first->color_as_sent, nullptr);
  Result<RgbdFrame> second = reader->load(1);
  ASSERT_TRUE(second.ok()) << second.error().message;
  EXPECT_TRUE(second->color.empty());
  EXPECT_EQ(second->sequence, 1u);
}

TEST_F(HalReplay, RecordReplayRecordGivesIdenticalFiles) {
  const fs::path first = root_ / "first";
  {
    Result<RecordingWriter> writer = RecordingWriter::create(first);
    ASSERT_TRUE(writer.ok()) << writer.error().message;
    ASSERT_TRUE(writer->append(frameWithColorAsSent(0, 0)).ok());
    ASSERT_TRUE(writer->append(syntheticFrame(1, 10 * kMs)).ok());
    ASSERT_TRUE(writer->append(frameWithColorAsSent(2, 20 * kMs)).ok());
  }
  ReplayOptions options;
  options.loop = false;
  SimulatedClock clock(0);
  std::unique_ptr<ReplayCamera> replay = openReplay(clock, first, options);
  ASSERT_TRUE(replay);
  ASSERT_TRUE(replay->start().ok());
  Seen seen;
  followTo(clock, *replay, seen, kNsPerSecond);
  replay->stop();
  ASSERT_EQ(seen.frames.size(), 3u);
  ASSERT_NE(seen.frames[0].color_as_sent, nullptr);
  EXPECT_EQ(*seen.frames[0].color_as_sent, *cameraJpeg(0));
  EXPECT_EQ(seen.frames[1].color_as_sent, nullptr);

  const fs::path again = root_ / "again";
  Result<RecordingWriter> writer = RecordingWriter::create(again);
  ASSERT_TRUE(writer.ok()) << writer.error().message;
  Result<RecordingReader> recorded = RecordingReader::open(first);
  ASSERT_TRUE(recorded.ok()) << recorded.error().message;
  for (size_t i = 0; i < seen.frames.size(); ++i) {
    // Replay retimes frames to its clock; the recorded times are put back so
    // that frames.csv can be compared too.
    RgbdFrame f = seen.frames[i];
    f.timestamp_ns = recorded->entries()[i].timestamp_ns;
    ASSERT_TRUE(writer->append(f).ok());
  }
  EXPECT_EQ(folderFiles(again), folderFiles(first));
}

TEST_F(HalReplay, WriterRefusesANonEmptyFolderAndASecondCamera) {
  const fs::path folder = root_ / "rec";
  fs::create_directories(folder);
  writeText(folder / "keep.txt", "mine");
  Result<RecordingWriter> refused = RecordingWriter::create(folder);
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.error().message.find(folder.string()), std::string::npos);
  EXPECT_NE(refused.error().message.find("not empty"), std::string::npos);
  EXPECT_EQ(readText(folder / "keep.txt"), "mine");

  Result<RecordingWriter> writer = RecordingWriter::create(root_ / "other");
  ASSERT_TRUE(writer.ok());
  ASSERT_TRUE(writer->append(syntheticFrame(0, 0)).ok());
  RgbdFrame moved = syntheticFrame(1, kMs);
  moved.camera.translation_mm.x = 25.0;
  const Status s = writer->append(moved);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.error().message.find("another camera model"), std::string::npos);
}

TEST_F(HalReplay, MalformedFramesCsvNamesFileAndLine) {
  const fs::path folder = root_ / "rec";
  recordSynthetic(folder, {{0, 0}, {1, 10 * kMs}});
  const std::string header = "index,sequence,timestamp_ns,depth,color\n";
  const std::string good = "1,0,0,depth/000001.png,color/000001.png\n";
  const std::string header6 = "index,sequence,timestamp_ns,depth,color,color_as_sent\n";
  const std::string good6 = "1,0,0,depth/000001.png,color/000001.png,\n";
  struct Case {
    std::string text;
    int line;
    std::string says;
  };
  const std::vector<Case> cases = {
      {"index;sequence\n" + good, 1, "header"},
      {header + good + "2,1,1x0,depth/000002.png,color/000002.png\n", 3, "timestamp_ns '1x0'"},
      {header + good + "2,-1,10,depth/000002.png,color/000002.png\n", 3, "sequence '-1'"},
      {header + good + "2,1,10,depth/000002.png\n", 3, "4 field(s), expected 5"},
      {header + good + "3,1,10,depth/000002.png,color/000002.png\n", 3, "index '3' should be 2"},
      {header + "1,0,50,depth/000001.png,color/000001.png\n" +
           "2,1,10,depth/000002.png,color/000002.png\n",
       3, "before the previous row's 50"},
      {header + good + "2,1,10,depth/../../etc/passwd,\n", 3, "not a file under depth/"},
      {header + good + "2,1,10,depth/000002.png,/tmp/x.png\n", 3, "not a file under color/"},
      // An old five-column header with a sixth field in a row.
      {header + good + "2,1,10,depth/000002.png,color/000002.png,\n", 3, "6 field(s), expected 5"},
      // The six-column header: every row has six fields, the last under color_as_sent/.
      {header6 + good6 + "2,1,10,depth/000002.png,color/000002.png\n", 3, "5 field(s), expected 6"},
      {header6 + good6 + "2,1,10,depth/000002.png,color/000002.png,color/000002.png\n", 3,
       "color_as_sent 'color/000002.png' is not a file under color_as_sent/"},
      {header6 + "1,0,0,depth/000001.png,color/000001.png,color_as_sent/../../x.jpg\n", 2,
       "not a file under color_as_sent/"},
  };
  const std::string csv = (folder / "frames.csv").string();
  for (const Case& c : cases) {
    writeText(folder / "frames.csv", c.text);
    Result<RecordingReader> reader = RecordingReader::open(folder);
    ASSERT_FALSE(reader.ok()) << c.says;
    const std::string& message = reader.error().message;
    EXPECT_EQ(message.rfind(csv + ":" + std::to_string(c.line) + ": ", 0), 0u) << message;
    EXPECT_NE(message.find(c.says), std::string::npos) << message;
  }
  writeText(folder / "frames.csv", header);
  Result<RecordingReader> empty = RecordingReader::open(folder);
  ASSERT_FALSE(empty.ok());
  EXPECT_NE(empty.error().message.find("no frames"), std::string::npos);

  writeText(folder / "frames.csv", header + good);
  fs::remove(folder / "camera.toml");
  Result<RecordingReader> no_camera = RecordingReader::open(folder);
  ASSERT_FALSE(no_camera.ok());
  EXPECT_NE(no_camera.error().message.find((folder / "camera.toml").string()), std::string::npos);
}

// --- replay -----------------------------------------------------------------

TEST_F(HalReplay, RecordingTheSimCameraThenReplayingGivesTheSameFrames) {
  const fs::path folder = root_ / "sim";
  std::vector<RgbdFrame> recorded;
  {
    SimulatedClock clock(2 * kNsPerSecond);
    sim::PlaneSpec spec;
    spec.width = 32;
    spec.height = 24;
    spec.depth_mm = 1000.0;
    spec.step_mm = 0.25;  // sub-millimetre steps, so that rounding shows
    sim::SimCamera camera(clock, std::make_unique<sim::PlaneFrameGenerator>(spec));
    ASSERT_TRUE(camera.start().ok());
    Result<RecordingWriter> writer = RecordingWriter::create(folder);
    ASSERT_TRUE(writer.ok());
    Seen seen;
    followTo(clock, camera, seen, clock.nowNs() + camera.slotOffsetNs(5));
    camera.stop();
    ASSERT_EQ(seen.frames.size(), 6u);
    for (const RgbdFrame& frame : seen.frames) {
      ASSERT_TRUE(writer->append(frame).ok());
    }
    recorded = seen.frames;
  }

  SimulatedClock clock(0);
  std::unique_ptr<ReplayCamera> replay = openReplay(clock, folder);
  ASSERT_TRUE(replay);
  EXPECT_EQ(formatCameraFile(replay->recording().camera()), formatCameraFile(recorded[0].camera));
  ASSERT_TRUE(replay->start().ok());
  Seen seen;
  followTo(clock, *replay, seen, replay->offsetNs(0, 5));
  ASSERT_EQ(seen.frames.size(), 6u);
  for (size_t i = 0; i < 6; ++i) {
    const RgbdFrame& got = seen.frames[i];
    EXPECT_EQ(got.sequence, recorded[i].sequence);
    EXPECT_EQ(got.timestamp_ns - seen.frames[0].timestamp_ns,
              recorded[i].timestamp_ns - recorded[0].timestamp_ns);
    EXPECT_TRUE(sameMat(got.depth_mm, roundedMillimetres(recorded[i].depth_mm))) << i;
    EXPECT_TRUE(sameMat(got.color, recorded[i].color)) << i;
  }
  // 1000.25 .. 1001.25 mm: the half-millimetre frame rounds up.
  EXPECT_EQ(seen.frames[2].depth_mm.at<float>(0, 0), 1001.0f);
  EXPECT_EQ(seen.frames[1].depth_mm.at<float>(0, 0), 1000.0f);
}

TEST_F(HalReplay, RecordedPaceDeliversAtTheRecordedIntervals) {
  const fs::path folder = root_ / "rec";
  // Irregular intervals 10, 40, 10 ms; mean 20 ms is the gap before the
  // first frame and between loops.
  recordSynthetic(folder, {{0, 500 * kMs}, {1, 510 * kMs}, {2, 550 * kMs}, {3, 560 * kMs}});
  SimulatedClock clock(100 * kMs);
  const int64_t t0 = clock.nowNs();
  std::unique_ptr<ReplayCamera> replay = openReplay(clock, folder);
  ASSERT_TRUE(replay);
  ASSERT_TRUE(replay->start().ok());
  const int64_t due[] = {20, 30, 70, 80, 100, 110, 150, 160};  // ms after start, two loops
  for (size_t n = 0; n < std::size(due); ++n) {
    EXPECT_EQ(replay->offsetNs(n / 4, n % 4), due[n] * kMs) << n;
    clock.advanceTo(t0 + due[n] * kMs - 1);
    Seen early;
    drain(*replay, early);
    EXPECT_TRUE(early.frames.empty()) << "frame " << n << " came early";
    clock.advanceTo(t0 + due[n] * kMs);
    Seen seen;
    drain(*replay, seen);
    ASSERT_EQ(seen.frames.size(), 1u) << "frame " << n;
    EXPECT_EQ(seen.frames[0].timestamp_ns, t0 + due[n] * kMs);
    EXPECT_EQ(seen.frames[0].sequence, n);
  }
  EXPECT_EQ(replay->stats().stalls, 0u);
  EXPECT_EQ(replay->stats().dropped_in_mailbox, 0u);
}

TEST_F(HalReplay, LoopingContinuesTheSequences) {
  const fs::path folder = root_ / "rec";
  // A recording with a gap of its own (12 missing): it is replayed as it was.
  recordSynthetic(folder, {{10, 0}, {11, 33 * kMs}, {13, 99 * kMs}});
  SimulatedClock clock(0);
  std::unique_ptr<ReplayCamera> replay = openReplay(clock, folder);
  ASSERT_TRUE(replay);
  ASSERT_TRUE(replay->start().ok());
  Seen seen;
  followTo(clock, *replay, seen, replay->offsetNs(2, 2));
  std::vector<uint64_t> sequences;
  for (const RgbdFrame& frame : seen.frames) {
    sequences.push_back(frame.sequence);
  }
  EXPECT_EQ(sequences, (std::vector<uint64_t>{10, 11, 13, 14, 15, 17, 18, 19, 21}));
  // Frames of a later loop carry the content of the recorded frame.
  EXPECT_TRUE(sameMat(seen.frames[4].color, syntheticFrame(11, 0).color));
  const CameraStats stats = replay->stats();
  EXPECT_EQ(stats.sequence_gaps, 3u);  // only the recorded one, once per loop
  EXPECT_EQ(stats.repeated, 0u);
  EXPECT_EQ(stats.disconnects, 0u);
}

TEST_F(HalReplay, WithoutLoopTheEndIsADisconnect) {
  const fs::path folder = root_ / "rec";
  recordSynthetic(folder, {{0, 0}, {1, 33 * kMs}});
  SimulatedClock clock(0);
  ReplayOptions options;
  options.loop = false;
  std::unique_ptr<ReplayCamera> replay = openReplay(clock, folder, options);
  ASSERT_TRUE(replay);
  ASSERT_TRUE(replay->start().ok());
  Seen seen;
  followTo(clock, *replay, seen, 2 * kNsPerSecond);
  EXPECT_EQ(seen.frames.size(), 2u);
  ASSERT_EQ(seen.changes.size(), 2u);
  EXPECT_EQ(seen.changes[1].event, CameraEvent::Disconnected);
  EXPECT_NE(seen.changes[1].reason.find("end of recording"), std::string::npos);
  EXPECT_EQ(replay->stats().stalls, 0u);
}

TEST_F(HalReplay, FastPaceGoesAsFastAsTheConsumerTakesAndDropsNothing) {
  const fs::path folder = root_ / "rec";
  // Recorded an hour apart: at the recorded pace this would take hours.
  recordSynthetic(folder, {{0, 0}, {1, 3600 * kNsPerSecond}, {2, 7200 * kNsPerSecond}});
  SimulatedClock clock(0);  // never advanced: fast replay does not wait on it
  ReplayOptions options;
  options.pace = ReplayPace::Fast;
  std::unique_ptr<ReplayCamera> replay = openReplay(clock, folder, options);
  ASSERT_TRUE(replay);
  ASSERT_TRUE(replay->start().ok());
  Seen seen;
  takeFrames(*replay, seen, 7);
  replay->stop();
  ASSERT_EQ(seen.frames.size(), 7u);
  for (size_t n = 0; n < 7; ++n) {
    EXPECT_EQ(seen.frames[n].sequence, n);
    EXPECT_EQ(seen.frames[n].timestamp_ns, replay->offsetNs(n / 3, n % 3));
  }
  EXPECT_EQ(seen.frames[1].timestamp_ns - seen.frames[0].timestamp_ns, 3600 * kNsPerSecond);
  EXPECT_EQ(replay->stats().dropped_in_mailbox, 0u);
}

TEST_F(HalReplay, AMissingFileMidWayIsADisconnectNamingIt) {
  const fs::path folder = root_ / "rec";
  recordSynthetic(folder, {{0, 0}, {1, 10 * kMs}, {2, 20 * kMs}});
  fs::remove(folder / "depth/000002.png");
  SimulatedClock clock(0);
  std::unique_ptr<ReplayCamera> replay = openReplay(clock, folder);
  ASSERT_TRUE(replay);
  ASSERT_TRUE(replay->start().ok());
  Seen seen;
  followTo(clock, *replay, seen, kNsPerSecond);
  ASSERT_EQ(seen.frames.size(), 1u);
  EXPECT_EQ(seen.frames[0].sequence, 0u);
  ASSERT_EQ(seen.changes.size(), 2u);
  EXPECT_EQ(seen.changes[1].event, CameraEvent::Disconnected);
  const std::string& reason = seen.changes[1].reason;
  EXPECT_NE(reason.find((folder / "frames.csv").string() + ":3:"), std::string::npos) << reason;
  EXPECT_NE(reason.find("000002.png"), std::string::npos) << reason;
  EXPECT_EQ(replay->stats().stalls, 0u);  // disconnected, not stalled

  // A restart plays from the beginning and meets the same problem.
  replay->stop();
  ASSERT_TRUE(replay->start().ok());
  Seen again;
  followTo(clock, *replay, again, clock.nowNs() + kNsPerSecond);
  EXPECT_EQ(again.frames.size(), 1u);
  EXPECT_EQ(replay->stats().disconnects, 1u);
}

TEST_F(HalReplay, ACorruptColourFileIsADisconnectNamingIt) {
  const fs::path folder = root_ / "rec";
  recordSynthetic(folder, {{0, 0}, {1, 10 * kMs}, {2, 20 * kMs}});
  writeText(folder / "color/000003.png", "not a png at all");
  SimulatedClock clock(0);
  std::unique_ptr<ReplayCamera> replay = openReplay(clock, folder);
  ASSERT_TRUE(replay);
  ASSERT_TRUE(replay->start().ok());
  Seen seen;
  followTo(clock, *replay, seen, kNsPerSecond);
  EXPECT_EQ(seen.frames.size(), 2u);
  ASSERT_FALSE(seen.changes.empty());
  EXPECT_EQ(seen.changes.back().event, CameraEvent::Disconnected);
  const std::string& reason = seen.changes.back().reason;
  EXPECT_NE(reason.find((folder / "frames.csv").string() + ":4:"), std::string::npos) << reason;
  EXPECT_NE(reason.find((folder / "color/000003.png").string()), std::string::npos) << reason;
}

// --- the registered backend -------------------------------------------------------

TEST_F(HalReplay, BackendReadsItsSettingsStrictly) {
  registerReplayBackend();
  registerReplayBackend();  // idempotent
  recordSynthetic(root_ / "recordings/visitor", {{0, 0}, {1, 10 * kMs}});
  SimulatedClock clock(0);
  const auto create = [&](const std::string& text) {
    static toml::table table;
    table = toml::parse(text, std::string("unit.toml"));
    const BackendContext ctx{clock, table["camera"]["replay"].as_table(), "unit.toml",
                             "camera.replay", root_};
    return createCamera("replay", ctx);
  };
  // Default folder, relative to the settings file's folder; fast, no loop.
  auto camera = create("[camera.replay]\npace = \"fast\"\nloop = false\n");
  ASSERT_TRUE(camera.ok()) << camera.error().message;
  ASSERT_TRUE((*camera)->start().ok());
  Seen seen;
  takeFrames(**camera, seen, 3);
  EXPECT_EQ(seen.frames.size(), 2u);  // then the end of the recording
  ASSERT_FALSE(seen.changes.empty());
  EXPECT_EQ(seen.changes.back().event, CameraEvent::Disconnected);
  (*camera)->stop();

  auto typo = create("[camera.replay]\nloop = true\npase = \"fast\"\n");
  ASSERT_FALSE(typo.ok());
  EXPECT_NE(typo.error().message.find("unit.toml:3"), std::string::npos) << typo.error().message;
  EXPECT_NE(typo.error().message.find("pase"), std::string::npos);

  auto bad_pace = create("[camera.replay]\npace = \"slow\"\n");
  ASSERT_FALSE(bad_pace.ok());
  EXPECT_NE(bad_pace.error().message.find("camera.replay.pace"), std::string::npos);

  auto missing = create("[camera.replay]\nfolder = \"nowhere\"\n");
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.error().message.find((root_ / "nowhere").string()), std::string::npos)
      << missing.error().message;

  bool replay_probed = false;
  for (const std::string& name : cameraBackends()) {
    replay_probed = replay_probed || name == "replay";
  }
  EXPECT_TRUE(replay_probed);
  for (const CameraInfo& info : probeCameras()) {
    EXPECT_NE(info.backend, "replay") << "a recording is not a device";
  }
}

}  // namespace
}  // namespace lenslet::hal::replay
