#pragma once
// The paper's point-cloud EIA: every point projected through the centre of
// each lens whose cell its projection hits, one panel pixel per lens,
// z-buffered (largest z, nearest the viewer, wins), no splatting. A point
// reaches about (z/g)^2 lenses, so the cost is O(points x (z/g)^2).

#include <opencv2/core/mat.hpp>

#include "pipeline/mesh/point_cloud.h"
#include "pipeline/optics/display_geometry.h"
#include "pipeline/render/render_spec.h"
#include "pipeline/render/thread_pool.h"

namespace lenslet {

class PointCloudEiaRenderer {
 public:
  PointCloudEiaRenderer(const DisplayGeometry& display, const RenderSpec& spec);

  // Renders into `eia` (CV_8UC3, eiaHeight x eiaWidth). Returns the number of
  // pixel writes that passed the z-test.
  // Runs on: the calling thread plus the pool's workers (bands of lens rows).
  size_t render(const PointCloud& cloud, ThreadPool& pool, cv::Mat& eia);

 private:
  const DisplayGeometry& display_;
  RenderSpec spec_;
  cv::Mat zbuffer_;  // CV_32FC1, reused across frames
};

}  // namespace lenslet
