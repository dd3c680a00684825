#pragma once
// How much a still scene flickers on the panel: the simulated Kinect v2
// films it again and again (only its noise changes), each frame becomes an
// EIA, and each EIA is reconstructed (CIIR) at the preset plane. Flicker is
// the mean PSNR between consecutive reconstructions: higher is steadier.

#include "pipeline/depth/temporal_depth_filter.h"
#include "pipeline/mesh/mesh_spec.h"
#include "pipeline/optics/display_spec.h"
#include "pipeline/optics/mapping_spec.h"
#include "pipeline/render/render_spec.h"
#include "pipeline/render/thread_pool.h"
#include "sim/world/scene_description.h"
#include "sim/world/simulated_kinect2.h"

namespace lenslet::sim {

struct FlickerSetup {
  DisplaySpec display;
  MappingSpec mapping;  // anchor Auto is replaced by the scene's subject centre
  MeshSpec mesh;
  RenderSpec render;
  ModelMethod method = ModelMethod::Polygon;
  double plane_mm = 43.0;
  int frames = 6;  // consecutive pairs: frames - 1
};

struct Flicker {
  double filtered_db = 0;    // with the temporal filter
  double unfiltered_db = 0;  // the raw stream, for comparison
};

// `filter` is applied as the service applies it (its `enabled` is ignored:
// both are measured). Throws std::invalid_argument for frames < 2.
Flicker measureFlicker(const SceneDescription& scene, const Kinect2SimSpec& kinect,
                       const FlickerSetup& setup, const TemporalFilterSpec& filter,
                       ThreadPool& pool);

}  // namespace lenslet::sim
