#include "sim/world/procedural_texture.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "sim/world/counter_random.h"

namespace lenslet::sim {

namespace {

cv::Vec3b mix(const cv::Vec3b& a, const cv::Vec3b& b, double w) {
  cv::Vec3b out;
  for (int c = 0; c < 3; ++c) {
    out[c] = static_cast<uint8_t>(std::lround(a[c] * (1.0 - w) + b[c] * w));
  }
  return out;
}

cv::Mat checker(const TextureDesc& d) {
  cv::Mat img(d.height_px, d.width_px, CV_8UC3);
  for (int y = 0; y < img.rows; ++y) {
    auto* row = img.ptr<cv::Vec3b>(y);
    const int cy = static_cast<int>((y + 0.5) / img.rows * d.squares_v);
    for (int x = 0; x < img.cols; ++x) {
      const int cx = static_cast<int>((x + 0.5) / img.cols * d.squares_u);
      row[x] = d.colors_bgr[static_cast<size_t>((cx + cy) & 1)];
    }
  }
  return img;
}

// Stripes of the two colours, each half a period wide, across the direction
// angle_deg (0: the colour changes along u). Edges are box-filtered over one
// texture pixel so that fine stripes do not alias in the texture itself.
cv::Mat stripes(const TextureDesc& d) {
  cv::Mat img(d.height_px, d.width_px, CV_8UC3);
  const double a = d.angle_deg * std::numbers::pi / 180.0;
  const double ca = std::cos(a), sa = std::sin(a);
  const double pixel = (std::abs(ca) / img.cols + std::abs(sa) / img.rows) / d.period;
  const double ramp = std::max(2.0 * pixel, 1e-9);  // in units of the triangle wave below
  for (int y = 0; y < img.rows; ++y) {
    auto* row = img.ptr<cv::Vec3b>(y);
    const double v = (y + 0.5) / img.rows;
    for (int x = 0; x < img.cols; ++x) {
      const double u = (x + 0.5) / img.cols;
      const double s = (u * ca + v * sa) / d.period;
      const double tri = std::abs(2.0 * (s - std::floor(s)) - 1.0);  // 1 at s = 0, 0 at s = 0.5
      const double w = std::clamp((tri - 0.5) / ramp + 0.5, 0.0, 1.0);
      row[x] = mix(d.colors_bgr[1], d.colors_bgr[0], w);
    }
  }
  return img;
}

cv::Mat gradient(const TextureDesc& d) {
  cv::Mat img(d.height_px, d.width_px, CV_8UC3);
  const double a = d.angle_deg * std::numbers::pi / 180.0;
  const double ca = std::cos(a), sa = std::sin(a);
  // The projection's range over the texture's corners.
  double lo = 1e300, hi = -1e300;
  for (double u : {0.0, 1.0}) {
    for (double v : {0.0, 1.0}) {
      lo = std::min(lo, u * ca + v * sa);
      hi = std::max(hi, u * ca + v * sa);
    }
  }
  for (int y = 0; y < img.rows; ++y) {
    auto* row = img.ptr<cv::Vec3b>(y);
    const double v = (y + 0.5) / img.rows;
    for (int x = 0; x < img.cols; ++x) {
      const double u = (x + 0.5) / img.cols;
      row[x] = mix(d.colors_bgr[0], d.colors_bgr[1], (u * ca + v * sa - lo) / (hi - lo));
    }
  }
  return img;
}

// Tileable value noise: per octave a lattice of hashed values (n cells across,
// wrapping), smoothstep-interpolated; octaves double the frequency and halve
// the amplitude.
cv::Mat noise(const TextureDesc& d) {
  const int w = d.width_px, h = d.height_px;
  std::vector<double> sum(static_cast<size_t>(w) * h, 0.0);
  double amplitude = 1.0, total = 0.0;
  for (int octave = 0; octave < d.octaves; ++octave) {
    const int nu = std::max(1, static_cast<int>(std::lround((1 << octave) / d.feature_size)));
    const int nv = std::max(1, static_cast<int>(std::lround(nu * static_cast<double>(h) / w)));
    std::vector<double> lattice(static_cast<size_t>(nu) * nv);
    for (size_t k = 0; k < lattice.size(); ++k) {
      lattice[k] = counterUniform(d.seed, static_cast<uint64_t>(octave), k, 0x6e6f697365ull);
    }
    // Per column and per row: lattice cells and smoothstep weights.
    auto axis = [](int pixels, int cells, std::vector<int>& i0, std::vector<int>& i1,
                   std::vector<double>& wt) {
      i0.resize(static_cast<size_t>(pixels));
      i1.resize(static_cast<size_t>(pixels));
      wt.resize(static_cast<size_t>(pixels));
      for (int p = 0; p < pixels; ++p) {
        const double x = (p + 0.5) / pixels * cells;
        const int c = std::min(static_cast<int>(x), cells - 1);
        const double f = x - c;
        i0[static_cast<size_t>(p)] = c;
        i1[static_cast<size_t>(p)] = (c + 1) % cells;
        wt[static_cast<size_t>(p)] = f * f * (3.0 - 2.0 * f);
      }
    };
    std::vector<int> x0, x1, y0, y1;
    std::vector<double> wx, wy;
    axis(w, nu, x0, x1, wx);
    axis(h, nv, y0, y1, wy);
    for (int y = 0; y < h; ++y) {
      const double* r0 = &lattice[static_cast<size_t>(y0[static_cast<size_t>(y)]) * nu];
      const double* r1 = &lattice[static_cast<size_t>(y1[static_cast<size_t>(y)]) * nu];
      const double fy = wy[static_cast<size_t>(y)];
      double* out = &sum[static_cast<size_t>(y) * w];
      for (int x = 0; x < w; ++x) {
        const size_t xs = static_cast<size_t>(x);
        const double top = r0[x0[xs]] + (r0[x1[xs]] - r0[x0[xs]]) * wx[xs];
        const double bottom = r1[x0[xs]] + (r1[x1[xs]] - r1[x0[xs]]) * wx[xs];
        out[x] += amplitude * (top + (bottom - top) * fy);
      }
    }
    total += amplitude;
    amplitude *= 0.5;
  }
  cv::Mat img(h, w, CV_8UC3);
  for (int y = 0; y < h; ++y) {
    auto* row = img.ptr<cv::Vec3b>(y);
    for (int x = 0; x < w; ++x) {
      // Sums of octaves crowd around 0.5; stretch the contrast.
      const double v = sum[static_cast<size_t>(y) * w + static_cast<size_t>(x)] / total;
      row[x] = mix(d.colors_bgr[0], d.colors_bgr[1], std::clamp((v - 0.5) * 1.8 + 0.5, 0.0, 1.0));
    }
  }
  return img;
}

// Lines of text (cv::putText, anti-aliased), repeated along each line with a
// different offset per line, `rows` lines per texture height.
cv::Mat text(const TextureDesc& d) {
  cv::Mat img(d.height_px, d.width_px, CV_8UC3,
              cv::Scalar(d.colors_bgr[1][0], d.colors_bgr[1][1], d.colors_bgr[1][2]));
  const cv::Scalar ink(d.colors_bgr[0][0], d.colors_bgr[0][1], d.colors_bgr[0][2]);
  const int font = cv::FONT_HERSHEY_SIMPLEX;
  const double row_height = static_cast<double>(img.rows) / d.text_rows;
  const int thickness = std::max(1, static_cast<int>(std::lround(row_height * 0.07)));
  int baseline = 0;
  const cv::Size unit = cv::getTextSize(d.text, font, 1.0, thickness, &baseline);
  const double scale = std::max(0.05, 0.6 * row_height / std::max(1, unit.height));
  const cv::Size size = cv::getTextSize(d.text, font, scale, thickness, &baseline);
  const int step = std::max(1, size.width);
  for (int r = 0; r < d.text_rows; ++r) {
    const int y = static_cast<int>(std::lround((r + 0.5) * row_height + 0.5 * size.height));
    const int offset = static_cast<int>((static_cast<int64_t>(r) * 7919) % step);
    for (int x = -offset; x < img.cols; x += step) {
      cv::putText(img, d.text, cv::Point(x, y), font, scale, ink, thickness, cv::LINE_AA);
    }
  }
  return img;
}

}  // namespace

cv::Mat renderTexture(const TextureDesc& desc) {
  switch (desc.kind) {
    case TextureKind::Solid: {
      const cv::Vec3b c = desc.colors_bgr[0];
      return cv::Mat(1, 1, CV_8UC3, cv::Scalar(c[0], c[1], c[2]));
    }
    case TextureKind::Image:
      return desc.image ? *desc.image : cv::Mat();
    case TextureKind::Checker:
      return checker(desc);
    case TextureKind::Stripes:
      return stripes(desc);
    case TextureKind::Text:
      return text(desc);
    case TextureKind::Gradient:
      return gradient(desc);
    case TextureKind::Noise:
      return noise(desc);
    case TextureKind::VertexColor:
      return cv::Mat();
  }
  return cv::Mat();
}

cv::Vec3b sampleTexture(const cv::Mat& texture, double u, double v) {
  const int w = texture.cols, h = texture.rows;
  const double x = u * w - 0.5;
  const double y = v * h - 0.5;
  const double fx0 = std::floor(x), fy0 = std::floor(y);
  const double fx = x - fx0, fy = y - fy0;
  auto wrap = [](double i, int n) {
    const double m = std::fmod(i, static_cast<double>(n));
    return static_cast<int>(m < 0 ? m + n : m);
  };
  const int x0 = wrap(fx0, w), x1 = wrap(fx0 + 1.0, w);
  const int y0 = wrap(fy0, h), y1 = wrap(fy0 + 1.0, h);
  const auto* r0 = texture.ptr<cv::Vec3b>(y0);
  const auto* r1 = texture.ptr<cv::Vec3b>(y1);
  cv::Vec3b out;
  for (int c = 0; c < 3; ++c) {
    const double top = r0[x0][c] + (r0[x1][c] - r0[x0][c]) * fx;
    const double bottom = r1[x0][c] + (r1[x1][c] - r1[x0][c]) * fx;
    out[c] = static_cast<uint8_t>(std::clamp(top + (bottom - top) * fy, 0.0, 255.0) + 0.5);
  }
  return out;
}

}  // namespace lenslet::sim
