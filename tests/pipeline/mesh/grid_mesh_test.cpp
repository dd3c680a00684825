// Which grid triangles buildGridMesh keeps, on hand-built depth grids:
// `polygon` drops a triangle only for an invalid vertex, `polygon-edge` also
// for a depth span beyond edge_depth_ratio * its mean depth
// (docs/spec/optics.md §7).
#include "pipeline/mesh/grid_mesh.h"

#include <cstdint>
#include <initializer_list>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

namespace lenslet {
namespace {

// A 4 x 3 pinhole depth camera (fx = fy = 100, principal point in the
// middle) and the identity-like map x = X, y = -Y, z = -(Z - 1000).
constexpr int kW = 4;
constexpr int kH = 3;

Intrinsics smallCamera() {
  Intrinsics c;
  c.width = kW;
  c.height = kH;
  c.fx = c.fy = 100;
  c.cx = 1.5;
  c.cy = 1.0;
  return c;
}

DisplayMapping unitMapping() {
  DisplayMapping m;
  m.anchor_mm = {0, 0, 1000};
  m.scale = 1.0;
  m.depth_scale = 1.0;
  m.central_depth_mm = 0.0;
  return m;
}

// Rows of kW depths in mm.
cv::Mat depthGrid(std::initializer_list<std::initializer_list<float>> rows) {
  cv::Mat depth(kH, kW, CV_32FC1);
  int v = 0;
  for (const auto& row : rows) {
    int u = 0;
    for (const float z : row) {
      depth.at<float>(v, u++) = z;
    }
    ++v;
  }
  return depth;
}

GridMesh build(const cv::Mat& depth, bool edge_aware, double edge_depth_ratio = 0.03) {
  const DepthRayTable rays(smallCamera());
  MappingSpec range;  // the paper's working range, named: the kiosk default's far limit is 2 m
  range.near_mm = 500;
  range.far_mm = 4500;
  MeshSpec spec;
  spec.edge_depth_ratio = edge_depth_ratio;
  GridMesh mesh;
  buildGridMesh(depth, rays, unitMapping(), range, edge_aware, spec, mesh);
  return mesh;
}

// Grid triangle index of block (u, v): 2 (v (kW - 1) + u) for (V1, V2, V4),
// one more for (V2, V3, V4).
size_t firstOfBlock(int u, int v) {
  return static_cast<size_t>(2 * (v * (kW - 1) + u));
}

TEST(GridMesh, FlatGridKeepsEveryTriangleInBothMethods) {
  const cv::Mat flat =
      depthGrid({{1000, 1000, 1000, 1000}, {1000, 1000, 1000, 1000}, {1000, 1000, 1000, 1000}});
  for (const bool edge_aware : {false, true}) {
    const GridMesh mesh = build(flat, edge_aware);
    // 3 x 2 blocks, two triangles each.
    EXPECT_EQ(mesh.gridTriangleCount(), 12u);
    EXPECT_EQ(mesh.triangleCount(), 12u);
  }
  const GridMesh mesh = build(flat, false);
  // Block (0, 0): (V1, V2, V4) = (0, 1, 4), (V2, V3, V4) = (1, 5, 4).
  EXPECT_EQ(std::vector<uint32_t>(mesh.triangles.begin(), mesh.triangles.begin() + 6),
            (std::vector<uint32_t>{0, 1, 4, 1, 5, 4}));
  // X = (u - 1.5) 10 mm, Y = (v - 1) 10 mm at Z = 1000; y = -Y, z = 0.
  EXPECT_DOUBLE_EQ(mesh.bounds.lo.x, -15.0);
  EXPECT_DOUBLE_EQ(mesh.bounds.hi.x, 15.0);
  EXPECT_DOUBLE_EQ(mesh.bounds.lo.y, -10.0);
  EXPECT_DOUBLE_EQ(mesh.bounds.hi.y, 10.0);
  EXPECT_DOUBLE_EQ(mesh.bounds.lo.z, 0.0);
  EXPECT_DOUBLE_EQ(mesh.bounds.hi.z, 0.0);
}

TEST(GridMesh, AnInteriorVertexWithoutDepthDropsItsSixTriangles) {
  // Vertex (1, 1) is V3 of block (0, 0)'s second triangle, V4 of both of
  // block (1, 0)'s, V2 of both of block (0, 1)'s and V1 of block (1, 1)'s
  // first: six of twelve.
  const cv::Mat hole =
      depthGrid({{1000, 1000, 1000, 1000}, {1000, 0, 1000, 1000}, {1000, 1000, 1000, 1000}});
  for (const bool edge_aware : {false, true}) {
    const GridMesh mesh = build(hole, edge_aware);
    EXPECT_EQ(mesh.triangleCount(), 6u);
    EXPECT_EQ(mesh.vertex_valid[5], 0);
    const std::vector<uint8_t> expected = {1, 0, 0, 0, 1, 1, 0, 0, 0, 1, 1, 1};
    EXPECT_EQ(mesh.triangle_kept, expected);
    // The invalid vertex sits on its left neighbour, so the dropped
    // triangles stay small, and it is not part of the bounds.
    EXPECT_EQ(mesh.vertex(5).x, mesh.vertex(4).x);
    EXPECT_EQ(mesh.vertex(5).z, mesh.vertex(4).z);
  }
}

TEST(GridMesh, DepthOutsideTheWorkingRangeIsAnInvalidVertex) {
  // Corner (0, 0) is in one triangle (block (0, 0)'s first); corner (3, 0)
  // in two (both of block (2, 0)), because the diagonal runs from V2 to V4.
  const cv::Mat near_corner =
      depthGrid({{400, 1000, 1000, 1000}, {1000, 1000, 1000, 1000}, {1000, 1000, 1000, 1000}});
  const GridMesh a = build(near_corner, false);
  EXPECT_EQ(a.triangleCount(), 11u);
  EXPECT_EQ(a.triangle_kept[firstOfBlock(0, 0)], 0);

  const cv::Mat far_corner =
      depthGrid({{1000, 1000, 1000, 5000}, {1000, 1000, 1000, 1000}, {1000, 1000, 1000, 1000}});
  const GridMesh b = build(far_corner, false);
  EXPECT_EQ(b.triangleCount(), 10u);
  EXPECT_EQ(b.triangle_kept[firstOfBlock(2, 0)], 0);
  EXPECT_EQ(b.triangle_kept[firstOfBlock(2, 0) + 1], 0);
  // 5000 mm would have put the bounds' far end at z = -4000.
  EXPECT_DOUBLE_EQ(b.bounds.lo.z, 0.0);
}

TEST(GridMesh, OnlyPolygonEdgeDropsTheTrianglesAcrossADepthJump) {
  // Columns 0-1 at 1 m, columns 2-3 at 2 m: the four triangles of blocks
  // (1, 0) and (1, 1) span 1000 mm, far beyond 0.03 * their mean depth.
  const cv::Mat jump =
      depthGrid({{1000, 1000, 2000, 2000}, {1000, 1000, 2000, 2000}, {1000, 1000, 2000, 2000}});
  const GridMesh polygon = build(jump, false);
  EXPECT_EQ(polygon.triangleCount(), 12u);  // the paper keeps the skin

  const GridMesh edge = build(jump, true);
  EXPECT_EQ(edge.triangleCount(), 8u);
  for (const int v : {0, 1}) {
    EXPECT_EQ(edge.triangle_kept[firstOfBlock(1, v)], 0) << "block (1, " << v << ")";
    EXPECT_EQ(edge.triangle_kept[firstOfBlock(1, v) + 1], 0) << "block (1, " << v << ")";
    EXPECT_EQ(edge.triangle_kept[firstOfBlock(0, v)], 1);
    EXPECT_EQ(edge.triangle_kept[firstOfBlock(2, v) + 1], 1);
  }
  EXPECT_EQ(edge.keptTriangles().size(), 3u * 8u);
}

TEST(GridMesh, TheEdgeThresholdGrowsWithDepth) {
  // A 20 mm step. At 1 m the crossing triangles' mean depth is 1006.7 or
  // 1013.3 mm, so a ratio of 0.015 allows 15.1 or 15.2 mm: dropped. At 2 m
  // it allows 30.1 or 30.2 mm: kept.
  const cv::Mat near_step =
      depthGrid({{1000, 1000, 1020, 1020}, {1000, 1000, 1020, 1020}, {1000, 1000, 1020, 1020}});
  EXPECT_EQ(build(near_step, true, 0.015).triangleCount(), 8u);
  // A ratio of 0.03 allows 30.2 mm at 1 m: kept.
  EXPECT_EQ(build(near_step, true, 0.03).triangleCount(), 12u);

  const cv::Mat far_step =
      depthGrid({{2000, 2000, 2020, 2020}, {2000, 2000, 2020, 2020}, {2000, 2000, 2020, 2020}});
  EXPECT_EQ(build(far_step, true, 0.015).triangleCount(), 12u);
}

TEST(GridMesh, EdgeRuleCountsOnlyTrianglesWithValidVertices) {
  // A hole beside the jump: its triangles go for the hole in both methods,
  // and polygon-edge drops the crossing ones that remain.
  const cv::Mat both =
      depthGrid({{1000, 1000, 2000, 2000}, {1000, 1000, 2000, 2000}, {0, 1000, 2000, 2000}});
  // Vertex (0, 2) is V4 of both triangles of block (0, 1).
  const GridMesh polygon = build(both, false);
  EXPECT_EQ(polygon.triangleCount(), 10u);
  const GridMesh edge = build(both, true);
  EXPECT_EQ(edge.triangleCount(), 6u);
}

}  // namespace
}  // namespace lenslet
