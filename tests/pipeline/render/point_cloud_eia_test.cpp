#include "pipeline/render/point_cloud_eia.h"

#include <set>

#include <gtest/gtest.h>

namespace lenslet {
namespace {

TEST(PointCloudEia, SinglePointLightsOnePixelPerLensAtTheHandComputedPixels) {
  const DisplayGeometry d{DisplaySpec{}};
  ThreadPool pool(2);
  PointCloudEiaRenderer renderer(d, RenderSpec{});
  PointCloud cloud;
  cloud.positions.push_back({1, 2, 43});
  cloud.colors.push_back({10, 200, 30});
  cv::Mat eia(d.eiaHeight(), d.eiaWidth(), CV_8UC3);
  const size_t written = renderer.render(cloud, pool, eia);

  // |c - P| < p z / (2g) = 8.25 mm per axis: columns with c_x in {-2.5, 2.5, 7.5}
  // (i = 14, 15, 16) and rows with c_y in {7.5, 2.5, -2.5} (j = 13, 14, 15): 9 lenses.
  std::set<std::pair<int, int>> lit;
  for (int y = 0; y < eia.rows; ++y) {
    for (int x = 0; x < eia.cols; ++x) {
      if (eia.at<cv::Vec3b>(y, x) != cv::Vec3b(0, 0, 0)) {
        EXPECT_EQ(eia.at<cv::Vec3b>(y, x), cv::Vec3b(10, 200, 30));
        lit.insert({x, y});
      }
    }
  }
  EXPECT_EQ(written, 9u);
  ASSERT_EQ(lit.size(), 9u);
  // Lens (15, 15): q = (2.954545, -3.863636) -> pixel (436, 441) (display_geometry_test).
  EXPECT_TRUE(lit.count({436, 441}));
  // Lens (14, 13) at (-2.5, 7.5): q = c + (c - P) g/43 = (-2.5 - 3.5 * 0.30303, 7.5 + 5.5 *
  // 0.30303) = (-3.560606, 9.166667) -> px = floor(-19.939 + 420) = 400, py = floor(420 - 51.333) =
  // 368.
  EXPECT_TRUE(lit.count({400, 368}));
  // Exactly one pixel in each of the nine lenses.
  std::set<std::pair<int, int>> lenses;
  for (const auto& [x, y] : lit) {
    lenses.insert({x / 28, y / 28});
  }
  EXPECT_EQ(lenses, (std::set<std::pair<int, int>>{{14, 13},
                                                   {15, 13},
                                                   {16, 13},
                                                   {14, 14},
                                                   {15, 14},
                                                   {16, 14},
                                                   {14, 15},
                                                   {15, 15},
                                                   {16, 15}}));
}

TEST(PointCloudEia, NearerPointWinsTheZBuffer) {
  const DisplayGeometry d{DisplaySpec{}};
  ThreadPool pool(2);
  PointCloudEiaRenderer renderer(d, RenderSpec{});
  PointCloud cloud;
  // Two points on one line through lens (15, 15)'s centre project to the same pixel there.
  const Vec3 c = d.lensCenter({15, 15});
  const Vec3 dir = normalized(Vec3{0.1, 0.05, 1.0});   // q - c = -(0.1, 0.05) g: inside the cell
  cloud.positions = {c + dir * 40.0, c + dir * 50.0};  // the second is nearer the viewer
  cloud.colors = {{255, 0, 0}, {0, 0, 255}};
  cv::Mat eia(d.eiaHeight(), d.eiaWidth(), CV_8UC3);
  renderer.render(cloud, pool, eia);
  const Vec3 q = d.projectThroughLens(cloud.positions[0], {15, 15});
  const PixelIndex px = *d.pixelAt(q.x, q.y);
  EXPECT_EQ(eia.at<cv::Vec3b>(px.y, px.x), cv::Vec3b(0, 0, 255));
}

}  // namespace
}  // namespace lenslet
