#pragma once

namespace lenslet {

enum class ModelMethod {
  Points,       // the paper's point-cloud baseline
  Polygon,      // the paper's grid triangulation, every triangle with valid vertices kept
  PolygonEdge,  // grid triangulation with the edge-aware rule
};

struct MeshSpec {
  // Edge-aware rule: a triangle is dropped when its depth span exceeds
  // edge_depth_ratio * (mean depth of its vertices). Depth noise and the
  // spacing of a slanted surface both grow with depth, so does the threshold.
  double edge_depth_ratio = 0.03;
};

}  // namespace lenslet
