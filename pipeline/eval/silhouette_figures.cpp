#include "pipeline/eval/silhouette_figures.h"

#include <stdexcept>

#include <opencv2/imgproc.hpp>

namespace lenslet {

namespace {

constexpr int kSkinMarginPx = 3;
constexpr int kClosingPx = 5;
constexpr int kRasterTolerancePx = 1;

cv::Mat disc(int radius) {
  return cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * radius + 1, 2 * radius + 1));
}

cv::Mat litMask(const cv::Mat& eia, const cv::Vec3b& background) {
  cv::Mat same;
  cv::inRange(eia, cv::Scalar(background[0], background[1], background[2]),
              cv::Scalar(background[0], background[1], background[2]), same);
  return same == 0;
}

}  // namespace

SilhouetteFigures measureSilhouettes(const cv::Mat& model_eia, const cv::Mat& points_eia,
                                     const DisplayGeometry& display, const cv::Vec3b& background) {
  for (const cv::Mat* m : {&model_eia, &points_eia}) {
    if (m->type() != CV_8UC3 || m->cols != display.eiaWidth() || m->rows != display.eiaHeight()) {
      throw std::invalid_argument("measureSilhouettes: EIAs must be CV_8UC3 at the EIA size");
    }
  }
  const cv::Mat model = litMask(model_eia, background);
  const cv::Mat points = litMask(points_eia, background);
  const cv::Mat dilate_kernel = disc(kSkinMarginPx);
  const cv::Mat close_kernel = disc(kClosingPx);
  size_t lit = 0, skins = 0, footprint = 0, missing = 0;
  for (int j = 0; j < display.lensesY(); ++j) {
    for (int i = 0; i < display.lensesX(); ++i) {
      const PixelSpan c = display.columnSpan(i), r = display.rowSpan(j);
      const cv::Rect cell(c.begin, r.begin, c.size(), r.size());
      // Copies, so that the morphology sees nothing outside the cell.
      const cv::Mat m = model(cell).clone();
      const cv::Mat p = points(cell).clone();
      cv::Mat grown, padded, closed;
      cv::dilate(p, grown, dilate_kernel);
      // Closed with room around the cell, so that its edges neither grow
      // the footprint nor erode it.
      const int pad = 2 * kClosingPx + 1;
      cv::copyMakeBorder(p, padded, pad, pad, pad, pad, cv::BORDER_CONSTANT, cv::Scalar(0));
      cv::morphologyEx(padded, closed, cv::MORPH_CLOSE, close_kernel);
      closed = closed(cv::Rect(pad, pad, cell.width, cell.height));
      lit += static_cast<size_t>(cv::countNonZero(m));
      skins += static_cast<size_t>(cv::countNonZero(m & ~grown));
      footprint += static_cast<size_t>(cv::countNonZero(closed));
      missing += static_cast<size_t>(cv::countNonZero(closed & ~m));
    }
  }
  SilhouetteFigures f;
  f.skins = lit ? static_cast<double>(skins) / static_cast<double>(lit) : 0.0;
  f.missing = footprint ? static_cast<double>(missing) / static_cast<double>(footprint) : 0.0;
  return f;
}

SilhouetteFigures measureSilhouettesAgainstFootprint(const cv::Mat& model_eia,
                                                     const cv::Mat& footprint,
                                                     const DisplayGeometry& display,
                                                     const cv::Vec3b& background) {
  if (model_eia.type() != CV_8UC3 || model_eia.cols != display.eiaWidth() ||
      model_eia.rows != display.eiaHeight() || footprint.type() != CV_8UC1 ||
      footprint.size() != model_eia.size()) {
    throw std::invalid_argument(
        "measureSilhouettesAgainstFootprint: the EIA must be CV_8UC3 and the footprint CV_8UC1, "
        "both at the EIA size");
  }
  const cv::Mat model = litMask(model_eia, background);
  // A square kernel: the tolerance is one pixel of either rasterisation,
  // diagonals included.
  const cv::Mat kernel = cv::getStructuringElement(
      cv::MORPH_RECT, cv::Size(2 * kRasterTolerancePx + 1, 2 * kRasterTolerancePx + 1));
  size_t lit = 0, skins = 0, covered = 0, missing = 0;
  for (int j = 0; j < display.lensesY(); ++j) {
    for (int i = 0; i < display.lensesX(); ++i) {
      const PixelSpan c = display.columnSpan(i), r = display.rowSpan(j);
      const cv::Rect cell(c.begin, r.begin, c.size(), r.size());
      const cv::Mat m = model(cell).clone();
      const cv::Mat f = footprint(cell).clone();
      cv::Mat grown, shrunk;
      cv::dilate(f, grown, kernel);
      // The cell's edge is not the footprint's: erode as if it went on.
      cv::erode(f, shrunk, kernel, cv::Point(-1, -1), 1, cv::BORDER_REPLICATE);
      lit += static_cast<size_t>(cv::countNonZero(m));
      skins += static_cast<size_t>(cv::countNonZero(m & ~grown));
      covered += static_cast<size_t>(cv::countNonZero(shrunk));
      missing += static_cast<size_t>(cv::countNonZero(shrunk & ~m));
    }
  }
  SilhouetteFigures out;
  out.skins = lit ? static_cast<double>(skins) / static_cast<double>(lit) : 0.0;
  out.missing = covered ? static_cast<double>(missing) / static_cast<double>(covered) : 0.0;
  return out;
}

}  // namespace lenslet
