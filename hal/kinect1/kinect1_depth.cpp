#include "hal/kinect1/kinect1_depth.h"

#include <cmath>
#include <cstring>

namespace lenslet::hal::kinect1 {
namespace {

constexpr double kScaleMm = 123.6;
constexpr double kRawPerRadian = 2842.5;
constexpr double kOffsetRadian = 1.1863;

// libfreenect's buffers need not be 2-byte aligned (fakenect hands out the
// bytes after a PGM header line): read each value with memcpy.
uint16_t valueAt(const void* data, int index) {
  uint16_t v = 0;
  std::memcpy(&v, static_cast<const unsigned char*>(data) + 2 * static_cast<size_t>(index), 2);
  return v;
}

}  // namespace

float rawDisparityToMm(uint16_t raw) {
  if (raw >= kRawNoDepth) {
    return 0.0f;
  }
  const double mm = kScaleMm * std::tan(raw / kRawPerRadian + kOffsetRadian);
  return mm > 0.0 && mm <= kMaxDepthMm ? static_cast<float>(mm) : 0.0f;
}

uint16_t mmToRawDisparity(double mm) {
  if (!(mm > 0.0)) {
    return kRawNoDepth;
  }
  const double raw = (std::atan(mm / kScaleMm) - kOffsetRadian) * kRawPerRadian;
  if (raw < 0.0 || raw >= kRawNoDepth) {
    return kRawNoDepth;
  }
  return static_cast<uint16_t>(std::lround(raw));
}

cv::Mat registeredToMm(const void* data) {
  cv::Mat mm(kHeight, kWidth, CV_32FC1);
  for (int r = 0; r < kHeight; ++r) {
    auto* out = mm.ptr<float>(r);
    for (int c = 0; c < kWidth; ++c) {
      out[c] = static_cast<float>(valueAt(data, r * kWidth + c));  // 0 stays "no depth"
    }
  }
  return mm;
}

cv::Mat rawToMm(const void* data) {
  cv::Mat mm(kHeight, kWidth, CV_32FC1);
  for (int r = 0; r < kHeight; ++r) {
    auto* out = mm.ptr<float>(r);
    for (int c = 0; c < kWidth; ++c) {
      out[c] = rawDisparityToMm(valueAt(data, r * kWidth + c) & 0x07ff);
    }
  }
  return mm;
}

cv::Mat registerToColor(const cv::Mat& depth_mm, const CameraModel& model) {
  cv::Mat out(model.color.height, model.color.width, CV_32FC1, cv::Scalar(0));
  for (int r = 0; r < depth_mm.rows; ++r) {
    const auto* in = depth_mm.ptr<float>(r);
    for (int c = 0; c < depth_mm.cols; ++c) {
      const float z = in[c];
      if (!(z > 0.0f)) {
        continue;
      }
      const Vec3 point =
          model.depth.unprojectRay(PixelCoord{static_cast<double>(c), static_cast<double>(r)}) * z;
      const Vec3 in_color = model.rotation * point + model.translation_mm;
      const std::optional<PixelCoord> px = model.color.project(in_color);
      if (!px) {
        continue;
      }
      const long u = std::lround(px->u);
      const long v = std::lround(px->v);
      if (u < 0 || v < 0 || u >= out.cols || v >= out.rows) {
        continue;
      }
      float& cell = out.at<float>(static_cast<int>(v), static_cast<int>(u));
      const auto zc = static_cast<float>(in_color.z);
      if (cell == 0.0f || zc < cell) {
        cell = zc;
      }
    }
  }
  return out;
}

CameraModel defaultKinect1Model() {
  CameraModel model;
  model.color = Intrinsics{kWidth, kHeight, 525.0, 525.0, 319.5, 239.5, {}};
  model.depth = Intrinsics{kWidth, kHeight, 580.0, 580.0, 319.5, 239.5, {}};
  model.translation_mm = Vec3{25.0, 0.0, 0.0};
  return model;
}

CameraModel registeredModel(const CameraModel& model) {
  CameraModel registered;
  registered.depth = model.color;
  registered.color = model.color;
  return registered;
}

}  // namespace lenslet::hal::kinect1
