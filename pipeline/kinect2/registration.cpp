#include "pipeline/kinect2/registration.h"

#include <algorithm>
#include <limits>
#include <stdexcept>

#include "pipeline/kinect2/raw_depth_layout.h"

namespace lenslet::kinect2 {
namespace {

constexpr int kW = kDepthWidth;
constexpr int kH = kDepthHeight;
constexpr float kDepthQ = 0.01f;              // "depth_q", hard-coded in the SDK (6)
constexpr float kColorQ = 0.002199f;          // "color_q"
constexpr float kOcclusionTolerance = 0.01f;  // relative depth behind the z-buffer

// The ten monomials in the order of the response: x^3, y^3, x^2y, xy^2, x^2,
// y^2, xy, x, y, 1.
float polynomial(const std::array<float, 10>& c, float x, float y) {
  return c[0] * x * x * x + c[1] * y * y * y + c[2] * x * x * y + c[3] * x * y * y + c[4] * x * x +
         c[5] * y * y + c[6] * x * y + c[7] * x + c[8] * y + c[9];
}

}  // namespace

Registration::Registration(const DepthCameraParams& d, const ColorCameraParams& c)
    : depth_(d), color_(c) {
  const std::size_t pixels = std::size_t{kW} * kH;
  sample_index_.resize(pixels);
  rx_.resize(pixels);
  ry_.resize(pixels);
  for (int y = 0; y < kH; ++y) {
    for (int x = 0; x < kW; ++x) {
      const std::size_t i = std::size_t(y) * kW + std::size_t(x);
      // 6.1: where undistorted pixel (x, y) lies in the distorted image.
      const float dx = (float(x) - d.cx) / d.fx, dy = (float(y) - d.cy) / d.fy;
      const float r2 = dx * dx + dy * dy;
      const float k = 1 + r2 * (d.k1 + r2 * (d.k2 + r2 * d.k3));
      const float xs = d.fx * (dx * k + d.p2 * (r2 + 2 * dx * dx) + 2 * d.p1 * dx * dy) + d.cx;
      const float ys = d.fy * (dy * k + d.p1 * (r2 + 2 * dy * dy) + 2 * d.p2 * dx * dy) + d.cy;
      const float xr = xs + 0.5f, yr = ys + 0.5f;
      sample_index_[i] =
          (xr >= 0 && xr < float(kW) && yr >= 0 && yr < float(kH)) ? int(yr) * kW + int(xr) : -1;
      const float mx = (float(x) - d.cx) * kDepthQ, my = (float(y) - d.cy) * kDepthQ;
      rx_[i] = polynomial(c.mx, mx, my) / (c.color_f * kColorQ) - c.shift_m / c.shift_d;
      ry_[i] = polynomial(c.my, mx, my) / kColorQ + c.color_cy;
    }
  }
}

void Registration::colorPixelOfDevicePixel(int x, int y, float z_mm, float& u, float& v) const {
  const std::size_t i = std::size_t(y) * kW + std::size_t(x);
  u = (rx_[i] + color_.shift_m / z_mm) * color_.color_f + color_.color_cx;
  v = ry_[i];
}

void Registration::apply(const cv::Mat& depth_mm, const cv::Mat& color_bgr,
                         cv::Mat& undistorted_depth_mm, cv::Mat& registered_bgr,
                         cv::Mat* occluded) const {
  if (depth_mm.type() != CV_32FC1 || depth_mm.rows != kH || depth_mm.cols != kW) {
    throw std::invalid_argument("Registration::apply: depth must be 424x512 CV_32FC1");
  }
  const int eighths = color_bgr.cols * 8 / kColorWidth;
  if (color_bgr.type() != CV_8UC3 || eighths < 1 || color_bgr.cols * 8 != eighths * kColorWidth ||
      color_bgr.rows * 8 != eighths * kColorHeight) {
    throw std::invalid_argument(
        "Registration::apply: colour must be CV_8UC3 of 1920x1080 or k/8 of it");
  }
  const float scale = float(eighths) / 8.0f;
  undistorted_depth_mm.create(kH, kW, CV_32FC1);
  registered_bgr.create(kH, kW, CV_8UC3);
  registered_bgr.setTo(cv::Scalar::all(0));
  if (occluded != nullptr) {
    occluded->create(kH, kW, CV_8UC1);
    occluded->setTo(cv::Scalar::all(0));
  }

  // Pass 1: undistorted depth and the colour pixel of each depth pixel, all
  // in device (mirrored) coordinates; -1 where there is none.
  const std::size_t pixels = std::size_t{kW} * kH;
  std::vector<float> z_device(pixels, 0.0f);
  std::vector<int> color_x(pixels, -1), color_y(pixels, -1);
  for (int y = 0; y < kH; ++y) {
    float* undistorted_row = undistorted_depth_mm.ptr<float>(y);
    for (int x = 0; x < kW; ++x) {
      const std::size_t i = std::size_t(y) * kW + std::size_t(x);
      const int s = sample_index_[i];
      // The public images are un-mirrored: device column x is column 511 - x.
      const float z = s < 0 ? 0.0f : depth_mm.at<float>(s / kW, kW - 1 - s % kW);
      undistorted_row[kW - 1 - x] = z;
      z_device[i] = z;
      if (!(z > 0.0f))
        continue;
      const int cx = int((rx_[i] + color_.shift_m / z) * color_.color_f + color_.color_cx + 0.5f);
      const int cy = int(ry_[i] + 0.5f);
      if (cx < 0 || cx >= kColorWidth || cy < 0 || cy >= kColorHeight)
        continue;
      color_x[i] = cx;
      color_y[i] = cy;
    }
  }

  // Pass 2: a z-buffer over the colour image, one padding row above and
  // below; each depth pixel claims a 5x3 window around its colour pixel.
  std::vector<float> zbuffer(std::size_t{kColorWidth} * (kColorHeight + 2),
                             std::numeric_limits<float>::infinity());
  for (std::size_t i = 0; i < pixels; ++i) {
    if (color_x[i] < 0)
      continue;
    const float z = z_device[i];
    for (int row = color_y[i]; row <= color_y[i] + 2; ++row) {  // padded rows cy-1 .. cy+1
      float* zrow = &zbuffer[std::size_t(row) * kColorWidth];
      for (int col = std::max(0, color_x[i] - 2); col <= std::min(kColorWidth - 1, color_x[i] + 2);
           ++col) {
        zrow[col] = std::min(zrow[col], z);
      }
    }
  }

  // Pass 3: colour where this depth pixel is the nearest surface.
  for (int y = 0; y < kH; ++y) {
    cv::Vec3b* out_row = registered_bgr.ptr<cv::Vec3b>(y);
    for (int x = 0; x < kW; ++x) {
      const std::size_t i = std::size_t(y) * kW + std::size_t(x);
      if (color_x[i] < 0)
        continue;
      const float z = z_device[i];
      const float nearest =
          zbuffer[std::size_t(color_y[i] + 1) * kColorWidth + std::size_t(color_x[i])];
      if ((z - nearest) / z > kOcclusionTolerance) {
        if (occluded != nullptr) {
          occluded->at<uint8_t>(y, kW - 1 - x) = 1;
        }
        continue;  // hidden behind a nearer surface
      }
      // The scaled image's pixel that holds the full-resolution pixel's centre.
      const int u = std::min(int(float(kColorWidth - 1 - color_x[i]) * scale + scale * 0.5f),
                             color_bgr.cols - 1);
      const int v = std::min(int(float(color_y[i]) * scale + scale * 0.5f), color_bgr.rows - 1);
      out_row[kW - 1 - x] = color_bgr.at<cv::Vec3b>(v, u);
    }
  }
}

CameraModel Registration::cameraModel() const {
  Intrinsics intrinsics;
  intrinsics.width = kW;
  intrinsics.height = kH;
  intrinsics.fx = depth_.fx;
  intrinsics.fy = depth_.fy;
  // 6.1 puts pixel x at coordinate x (no half-pixel shift), as CameraModel
  // does; un-mirroring maps device column x to 511 - x.
  intrinsics.cx = double(kW - 1) - depth_.cx;
  intrinsics.cy = depth_.cy;
  CameraModel model;
  model.depth = intrinsics;
  model.color = intrinsics;
  return model;
}

}  // namespace lenslet::kinect2
