#include "pipeline/render/point_cloud_eia.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace lenslet {

namespace {
bool inSpan(const PixelSpan& span, int k) {
  return k >= span.begin && k < span.end;
}
}  // namespace

PointCloudEiaRenderer::PointCloudEiaRenderer(const DisplayGeometry& display, const RenderSpec& spec)
    : display_(display), spec_(spec) {}

size_t PointCloudEiaRenderer::render(const PointCloud& cloud, ThreadPool& pool, cv::Mat& eia) {
  if (eia.type() != CV_8UC3 || eia.cols != display_.eiaWidth() ||
      eia.rows != display_.eiaHeight()) {
    throw std::invalid_argument("PointCloudEiaRenderer: EIA buffer has the wrong size or type");
  }
  // Pixels under a lens start as background, the rest (outside every cell) black.
  eia.setTo(cv::Scalar(0, 0, 0));
  const cv::Scalar background(spec_.background_rgb[2], spec_.background_rgb[1],
                              spec_.background_rgb[0]);
  for (int j = 0; j < display_.lensesY(); ++j) {
    for (int i = 0; i < display_.lensesX(); ++i) {
      const PixelSpan c = display_.columnSpan(i);
      const PixelSpan r = display_.rowSpan(j);
      eia(cv::Rect(c.begin, r.begin, c.size(), r.size())).setTo(background);
    }
  }
  zbuffer_.create(eia.rows, eia.cols, CV_32FC1);
  zbuffer_.setTo(-std::numeric_limits<float>::infinity());

  const double p = display_.lensPitch();
  const double g = display_.gap();
  const int nx = display_.lensesX();
  const int ny = display_.lensesY();
  // Bands of lens rows: each band owns a disjoint set of EIA rows, so the
  // z-buffer needs no locks. Every band scans all points; the per-point work
  // outside the band is two comparisons.
  const int bands = std::min(ny, 4 * pool.threadCount());
  std::atomic<size_t> written{0};
  pool.parallelFor(
      static_cast<size_t>(bands),
      [&](size_t band_begin, size_t band_end) {
        size_t local = 0;
        for (size_t band = band_begin; band < band_end; ++band) {
          const int j_first = static_cast<int>(band) * ny / bands;
          const int j_last = static_cast<int>(band + 1) * ny / bands;  // exclusive
          for (size_t n = 0; n < cloud.positions.size(); ++n) {
            const Vec3& P = cloud.positions[n];
            if (P.z == 0.0) {
              continue;
            }
            // |q - c| < p/2 per axis  <=>  |c - P| < p |z| / (2g): the lenses whose
            // cell the projection can hit, found without visiting the others.
            const double reach = p * std::abs(P.z) / (2.0 * g);
            const int i_lo =
                std::max(0, static_cast<int>(std::floor((P.x - reach) / p + nx * 0.5 - 0.5)));
            const int i_hi =
                std::min(nx - 1, static_cast<int>(std::ceil((P.x + reach) / p + nx * 0.5 - 0.5)));
            int j_lo =
                std::max(0, static_cast<int>(std::floor(ny * 0.5 - 0.5 - (P.y + reach) / p)));
            int j_hi =
                std::min(ny - 1, static_cast<int>(std::ceil(ny * 0.5 - 0.5 - (P.y - reach) / p)));
            j_lo = std::max(j_lo, j_first);
            j_hi = std::min(j_hi, j_last - 1);
            for (int j = j_lo; j <= j_hi; ++j) {
              for (int i = i_lo; i <= i_hi; ++i) {
                const LensIndex lens{i, j};
                const Vec3 q = display_.projectThroughLens(P, lens);
                if (!display_.cellContains(lens, q.x, q.y)) {
                  continue;
                }
                auto pixel = display_.pixelAt(q.x, q.y);
                // With the exact pitch ratio a pixel on a cell border can contain q
                // while its centre (and so its light) belongs to the neighbour
                // lens; it is not this lens's pixel. (Never happens with the
                // integer profile, where cells and pixels align.) This also keeps
                // every write inside this band's rows.
                if (!pixel || !inSpan(display_.columnSpan(i), pixel->x) ||
                    !inSpan(display_.rowSpan(j), pixel->y)) {
                  continue;
                }
                float& z = zbuffer_.at<float>(pixel->y, pixel->x);
                if (P.z > z) {
                  z = static_cast<float>(P.z);
                  const Bgr& bgr = cloud.colors[n];
                  eia.at<cv::Vec3b>(pixel->y, pixel->x) = cv::Vec3b(bgr[0], bgr[1], bgr[2]);
                  ++local;
                }
              }
            }
          }
        }
        written += local;
      },
      1);
  return written.load();
}

}  // namespace lenslet
