#include "pipeline/eval/ciir.h"

#include <cmath>
#include <stdexcept>
#include <vector>

#include "pipeline/render/thread_pool.h"

namespace lenslet {

namespace {

// One lens that an output column (or row) draws on, and where the sample falls.
struct Tap {
  int lens;
  double pixel;  // continuous EIA pixel coordinate of q along this axis
};

// The CIIR is separable: q_x depends on (c_x, x) only and the cell test is per
// axis, so each output column and row gets its list of taps once.
std::vector<std::vector<Tap>> axisTaps(const DisplayGeometry& d, int outputs, double z_r,
                                       bool y_axis) {
  const int lenses = y_axis ? d.lensesY() : d.lensesX();
  const double extent = lenses * d.lensPitch();
  const double pitch = d.lensPitch();
  const double g = d.gap();
  std::vector<std::vector<Tap>> taps(static_cast<size_t>(outputs));
  for (int o = 0; o < outputs; ++o) {
    // Output pixel centre; y runs downward in rows.
    const double s = ((o + 0.5) / outputs - 0.5) * extent;
    const double coord = y_axis ? -s : s;
    const std::vector<int> range =
        y_axis ? d.ciirLensRows(coord, z_r) : d.ciirLensColumns(coord, z_r);
    for (int k : range) {
      const double c = y_axis ? (lenses * 0.5 - k - 0.5) * pitch : (k + 0.5 - lenses * 0.5) * pitch;
      const double q = c + (c - coord) * g / z_r;
      // Same half-open cells as DisplayGeometry::lensAt.
      const int cell = y_axis ? static_cast<int>(std::floor(lenses * 0.5 - q / pitch))
                              : static_cast<int>(std::floor(q / pitch + lenses * 0.5));
      if (cell != k) {
        continue;
      }
      taps[static_cast<size_t>(o)].push_back({k, y_axis ? d.pixelCoordY(q) : d.pixelCoordX(q)});
    }
  }
  return taps;
}

}  // namespace

cv::Size ciirSize(const DisplayGeometry& display) {
  const int w =
      static_cast<int>(std::lround(display.lensesX() * display.lensPitch() / display.pixelPitch()));
  const int h =
      static_cast<int>(std::lround(display.lensesY() * display.lensPitch() / display.pixelPitch()));
  return {w, h};
}

cv::Mat reconstructCiir(const cv::Mat& eia, const DisplayGeometry& display, double z_r,
                        ThreadPool* pool) {
  if (!(z_r > 0)) {
    throw std::invalid_argument("reconstructCiir: z_r must be > 0");
  }
  if (eia.type() != CV_8UC3 || eia.cols != display.eiaWidth() || eia.rows != display.eiaHeight()) {
    throw std::invalid_argument("reconstructCiir: EIA has the wrong size or type");
  }
  const cv::Size size = ciirSize(display);
  const auto col_taps = axisTaps(display, size.width, z_r, false);
  const auto row_taps = axisTaps(display, size.height, z_r, true);
  cv::Mat out(size, CV_8UC3, cv::Scalar(0, 0, 0));
  const int w = eia.cols;
  const int h = eia.rows;

  auto rows = [&](size_t begin, size_t end) {
    for (size_t oy = begin; oy < end; ++oy) {
      cv::Vec3b* dst = out.ptr<cv::Vec3b>(static_cast<int>(oy));
      for (int ox = 0; ox < size.width; ++ox) {
        double sum[3] = {0, 0, 0};
        int count = 0;
        for (const Tap& ty : row_taps[oy]) {
          const double vc = std::clamp(ty.pixel, 0.0, h - 1.0);
          const int v0 = std::min(static_cast<int>(vc), h - 1);
          const int v1 = std::min(v0 + 1, h - 1);
          const double fv = vc - v0;
          const cv::Vec3b* r0 = eia.ptr<cv::Vec3b>(v0);
          const cv::Vec3b* r1 = eia.ptr<cv::Vec3b>(v1);
          for (const Tap& tx : col_taps[static_cast<size_t>(ox)]) {
            const double uc = std::clamp(tx.pixel, 0.0, w - 1.0);
            const int u0 = std::min(static_cast<int>(uc), w - 1);
            const int u1 = std::min(u0 + 1, w - 1);
            const double fu = uc - u0;
            for (int c = 0; c < 3; ++c) {
              const double top = r0[u0][c] * (1 - fu) + r0[u1][c] * fu;
              const double bottom = r1[u0][c] * (1 - fu) + r1[u1][c] * fu;
              sum[c] += top * (1 - fv) + bottom * fv;
            }
            ++count;
          }
        }
        if (count > 0) {
          dst[ox] = cv::Vec3b(static_cast<uint8_t>(std::lround(sum[0] / count)),
                              static_cast<uint8_t>(std::lround(sum[1] / count)),
                              static_cast<uint8_t>(std::lround(sum[2] / count)));
        }
      }
    }
  };
  if (pool != nullptr) {
    pool->parallelFor(static_cast<size_t>(size.height), rows);
  } else {
    rows(0, static_cast<size_t>(size.height));
  }
  return out;
}

}  // namespace lenslet
