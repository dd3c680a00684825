// The Kinect v1 backend against libfreenect's own replay library, fakenect:
// the real libfreenect calls, made by our backend, answered from a recording.
//
// Run without arguments, the program writes a small recording in fakenect's
// format (INDEX.txt naming one file per record, "d-<time>-<timestamp>-..."
// for depth, "r-..." for RGB; each file a one-line PGM/PPM header then the
// raw frame: 640x480 little-endian 11-bit disparity, or 640x480 RGB bytes),
// then runs itself again with --replay under LD_LIBRARY_PATH=<fakenect dir>
// and FAKENECT_PATH=<recording>, where the backend must deliver the known
// depth in millimetres, registered to colour, then report Disconnected when
// the recording ends (fakenect's freenect_process_events then fails).
// Exit 0 pass, 1 fail, 77 skip (no fakenect).
//
// The scene: the left half of the depth image is a plane at 1000, 1200,
// 1400 mm in the three depth frames, the right half at 2000 mm; the top 60
// rows have no depth. The colour image is red on the left, blue on the right.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <optional>
#include <sstream>
#include <string>
#include <variant>
#include <vector>

#include <opencv2/core.hpp>
#include <poll.h>
#include <sys/wait.h>
#include <unistd.h>

#include "hal/backend_registry.h"
#include "hal/clock.h"
#include "hal/kinect1/kinect1_backend.h"
#include "hal/kinect1/kinect1_camera.h"
#include "hal/kinect1/kinect1_depth.h"

namespace fs = std::filesystem;
using namespace lenslet;
using hal::kinect1::kHeight;
using hal::kinect1::kWidth;

namespace {

constexpr int kSkip = 77;
constexpr int kNoDepthRows = 60;
constexpr double kFarMm = 2000.0;

double nearMm(uint64_t frame) {
  return 1000.0 + 200.0 * static_cast<double>(frame);
}

int failures = 0;

void check(bool ok, const std::string& what) {
  if (!ok) {
    ++failures;
    std::cerr << "FAIL: " << what << "\n";
  }
}

void writeDepth(const fs::path& file, double near_mm) {
  std::ofstream out(file, std::ios::binary);
  out << "P5 640 480 65535\n";
  const uint16_t near_raw = hal::kinect1::mmToRawDisparity(near_mm);
  const uint16_t far_raw = hal::kinect1::mmToRawDisparity(kFarMm);
  for (int r = 0; r < kHeight; ++r) {
    for (int c = 0; c < kWidth; ++c) {
      const uint16_t v = r < kNoDepthRows ? hal::kinect1::kRawNoDepth
                         : c < kWidth / 2 ? near_raw
                                          : far_raw;
      const char bytes[2] = {static_cast<char>(v & 0xff), static_cast<char>(v >> 8)};
      out.write(bytes, 2);
    }
  }
}

void writeRgb(const fs::path& file) {
  std::ofstream out(file, std::ios::binary);
  out << "P6 640 480 255\n";
  for (int r = 0; r < kHeight; ++r) {
    for (int c = 0; c < kWidth; ++c) {
      const char red[3] = {static_cast<char>(255), 0, 0};
      const char blue[3] = {0, 0, static_cast<char>(255)};
      out.write(c < kWidth / 2 ? red : blue, 3);
    }
  }
}

// Records 33 ms apart, so that fakenect's paced replay takes ~0.2 s.
void writeRecording(const fs::path& dir) {
  std::ofstream index(dir / "INDEX.txt");
  const auto name = [](char type, int k, const char* ext) {
    std::ostringstream s;
    s << type << '-' << 1000.0 + 0.033 * k << "000-" << 1000 + k << "-lenslet." << ext;
    return s.str();
  };
  int k = 0;
  for (uint64_t frame = 0; frame < 3; ++frame) {
    const std::string rgb = name('r', k++, "ppm");
    writeRgb(dir / rgb);
    index << rgb << "\n";
    const std::string depth = name('d', k++, "pgm");
    writeDepth(dir / depth, nearMm(frame));
    index << depth << "\n";
  }
}

bool runningOnFakenect() {
  std::ifstream maps("/proc/self/maps");
  std::string line;
  while (std::getline(maps, line)) {
    if (line.find("/fakenect/libfreenect") != std::string::npos) {
      return true;
    }
  }
  return false;
}

// Median of the non-zero depth in a small window (forward-mapped depth can
// have a missing pixel here and there).
double depthAt(const cv::Mat& depth, int row, int col) {
  std::vector<float> values;
  for (int r = row - 2; r <= row + 2; ++r) {
    for (int c = col - 2; c <= col + 2; ++c) {
      const float v = depth.at<float>(r, c);
      if (v > 0.0f) {
        values.push_back(v);
      }
    }
  }
  if (values.empty()) {
    return 0.0;
  }
  std::nth_element(values.begin(), values.begin() + values.size() / 2, values.end());
  return values[values.size() / 2];
}

int replay() {
  if (!runningOnFakenect()) {
    std::cerr << "FAIL: libfreenect is not fakenect's (LD_LIBRARY_PATH not honoured)\n";
    return 1;
  }
  hal::SteadyClock clock;
  hal::kinect1::registerKinect1Backend();
  const hal::BackendContext ctx{clock, nullptr, "", "camera.kinect1", {}};
  Result<std::unique_ptr<hal::DepthCamera>> made = hal::createCamera("kinect1", ctx);
  if (!made) {
    std::cerr << "FAIL: " << made.error().message << "\n";
    return 1;
  }
  hal::DepthCamera& camera = **made;
  if (Status s = camera.start(); !s) {
    std::cerr << "FAIL: start: " << s.error().message << "\n";
    return 1;
  }
  std::vector<std::string> log;
  std::vector<RgbdFrame> frames;
  std::string reason;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (reason.empty() && std::chrono::steady_clock::now() < deadline) {
    pollfd p{camera.eventFd(), POLLIN, 0};
    (void)::poll(&p, 1, 20);
    while (std::optional<hal::CameraMessage> m = camera.take()) {
      if (auto* f = std::get_if<RgbdFrame>(&*m)) {
        log.push_back(std::string("F").append(std::to_string(f->sequence)));
        frames.push_back(*f);
      } else {
        const auto& change = std::get<hal::CameraStateChange>(*m);
        log.push_back(hal::toString(change.event));
        if (change.event == hal::CameraEvent::Disconnected) {
          reason = change.reason;
        }
      }
    }
  }
  const bool registers = dynamic_cast<hal::kinect1::Kinect1Camera&>(camera).libraryRegisters();
  camera.stop();
  std::string joined;
  for (const std::string& s : log) {
    joined += s + " ";
  }
  std::cout << "seen: " << joined << "\n";

  check(!registers, "fakenect 0.5 offers only 11-bit depth: the software path must be taken");
  check(reason == "kinect1 #0: freenect_process_events failed (-1)",
        "Disconnected when the recording ends, got '" + reason + "'");
  check(!log.empty() && log.front() == "streaming", "Streaming comes first");
  check(!frames.empty(), "at least one frame");
  for (const RgbdFrame& f : frames) {
    const std::string at = " (frame " + std::to_string(f.sequence) + ")";
    check(f.sequence < 3, "sequence within the recording" + at);
    check(f.depth_mm.type() == CV_32FC1 && f.depth_mm.cols == kWidth && f.depth_mm.rows == kHeight,
          "640x480 float depth" + at);
    check(f.color.type() == CV_8UC3 && f.color.cols == kWidth && f.color.rows == kHeight,
          "640x480 BGR colour" + at);
    check(f.camera.colorRegisteredToDepth() && f.camera.color.fx == 525.0,
          "the frame carries the registered (colour) model" + at);
    if (f.depth_mm.empty() || f.color.empty()) {
      continue;
    }
    const double near_mm = nearMm(f.sequence);
    const double left = depthAt(f.depth_mm, 300, 160);
    const double right = depthAt(f.depth_mm, 300, 480);
    std::cout << "frame " << f.sequence << ": left " << left << " mm, right " << right
              << " mm, at column 328: " << depthAt(f.depth_mm, 300, 328) << " mm\n";
    // Raw disparity is quantised: ~3 mm per step at 1 m, ~11 at 2 m.
    check(std::abs(left - near_mm) < 10.0, "left plane near " + std::to_string(near_mm) + at);
    check(std::abs(right - kFarMm) < 20.0, "right plane near 2000 mm" + at);
    check(left < right, "the near plane is nearer" + at);
    // Registration moves the near plane's edge right by 525 * 25 / z px
    // (13 at 1 m) and the far plane's by 7: at column 328 the near plane
    // occludes the far one. Unregistered, column 328 would be far.
    check(std::abs(depthAt(f.depth_mm, 300, 328) - near_mm) < 10.0,
          "registered: near plane at column 328" + at);
    check(f.depth_mm.at<float>(50, 160) == 0.0f, "the rows without depth stay empty" + at);
    check(f.color.at<cv::Vec3b>(300, 160) == cv::Vec3b(0, 0, 255), "left is red (BGR)" + at);
    check(f.color.at<cv::Vec3b>(300, 480) == cv::Vec3b(255, 0, 0), "right is blue (BGR)" + at);
  }
  for (size_t i = 1; i < frames.size(); ++i) {
    check(frames[i].sequence > frames[i - 1].sequence, "sequences increase");
  }
  return failures == 0 ? 0 : 1;
}

int recordAndReplay(const char* self) {
  const fs::path fakenect_dir = LENSLET_FAKENECT_DIR;
  if (!fs::exists(fakenect_dir / "libfreenect.so.0.5")) {
    std::cout << "SKIP: fakenect not found at '" << fakenect_dir.string()
              << "' (package libfreenect-bin)\n";
    return kSkip;
  }
  char pattern[] = "/tmp/lenslet-fakenect-XXXXXX";
  if (::mkdtemp(pattern) == nullptr) {
    std::perror("mkdtemp");
    return 1;
  }
  const fs::path dir = pattern;
  writeRecording(dir);
  const pid_t child = ::fork();
  if (child == 0) {
    const char* old = std::getenv("LD_LIBRARY_PATH");
    const std::string path = fakenect_dir.string() + (old != nullptr ? std::string(":") + old : "");
    ::setenv("LD_LIBRARY_PATH", path.c_str(), 1);
    ::setenv("FAKENECT_PATH", dir.c_str(), 1);
    ::execl("/proc/self/exe", self, "--replay", static_cast<char*>(nullptr));
    std::perror("execl");
    std::_Exit(1);
  }
  int status = 0;
  ::waitpid(child, &status, 0);
  std::error_code ec;
  fs::remove_all(dir, ec);
  if (!WIFEXITED(status)) {
    std::cerr << "FAIL: the replay did not exit normally (signal " << WTERMSIG(status) << ")\n";
    return 1;
  }
  return WEXITSTATUS(status);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc >= 2 && std::string(argv[1]) == "--replay") {
    return replay();
  }
  return recordAndReplay(argv[0]);
}
