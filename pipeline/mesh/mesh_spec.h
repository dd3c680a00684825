#pragma once

namespace lenslet {

enum class ModelMethod {
  Points,          // the paper's point-cloud baseline
  Polygon,         // the paper's grid triangulation, every triangle with valid vertices kept
  PolygonEdge,     // grid triangulation with the edge-aware (fixed ratio) rule
  PolygonOutline,  // the kiosk's default: cut at depth edges by the Kinect's noise, outline
                   // extended to the valid pixels' footprint (pipeline/mesh/outline_mesh.h)
};

// The name the configuration and the tools use.
constexpr const char* modelMethodName(ModelMethod m) {
  switch (m) {
    case ModelMethod::Points:
      return "points";
    case ModelMethod::Polygon:
      return "polygon";
    case ModelMethod::PolygonEdge:
      return "polygon-edge";
    case ModelMethod::PolygonOutline:
      return "polygon-outline";
  }
  return "?";
}

struct MeshSpec {
  // Edge-aware rule: a triangle is dropped when its depth span exceeds
  // edge_depth_ratio * (mean depth of its vertices). Depth noise and the
  // spacing of a slanted surface both grow with depth, so does the threshold.
  double edge_depth_ratio = 0.03;

  // polygon-outline's discontinuity rule (pipeline/mesh/depth_discontinuity.h):
  // two neighbouring readings belong to one surface when their difference
  // fits a surface seen at up to max_incidence_deg, plus noise_sigmas of the
  // Kinect v2 noise at that angle.
  double max_incidence_deg = 75.0;
  double noise_sigmas = 3.0;
};

}  // namespace lenslet
