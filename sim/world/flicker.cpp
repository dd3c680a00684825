#include "sim/world/flicker.h"

#include <stdexcept>
#include <utility>
#include <vector>

#include <opencv2/core.hpp>

#include "pipeline/eval/ciir.h"
#include "pipeline/eval/image_metrics.h"
#include "pipeline/render/frame_renderer.h"

namespace lenslet::sim {

Flicker measureFlicker(const SceneDescription& scene, const Kinect2SimSpec& kinect,
                       const FlickerSetup& setup, const TemporalFilterSpec& filter,
                       ThreadPool& pool) {
  if (setup.frames < 2) {
    throw std::invalid_argument("measureFlicker: needs at least 2 frames");
  }
  SimulatedKinect2 camera(scene, kinect, pool.threadCount());
  // The scene frozen at t = 0: every capture differs by its noise alone.
  std::vector<RgbdFrame> captures;
  for (int k = 0; k < setup.frames; ++k) {
    captures.push_back(camera.capture(0.0, static_cast<uint64_t>(k + 1)));
  }
  MappingSpec mapping = setup.mapping;
  if (mapping.anchor == AnchorMode::Auto) {
    mapping.anchor = AnchorMode::Fixed;
    mapping.fixed_anchor_mm = camera.world().subjectCentre();
  }
  FrameRenderer renderer(setup.display, mapping, setup.mesh, setup.render, pool);

  TemporalFilterSpec on = filter;
  on.enabled = true;
  TemporalFilterSpec off = filter;
  off.enabled = false;
  Flicker out;
  const std::pair<TemporalFilterSpec, double*> runs[] = {{on, &out.filtered_db},
                                                         {off, &out.unfiltered_db}};
  for (const auto& [spec, result] : runs) {
    TemporalDepthFilter temporal(spec);
    cv::Mat previous;
    double sum = 0;
    for (const RgbdFrame& capture : captures) {
      RgbdFrame frame = capture;
      frame.depth_mm = temporal.apply(capture.depth_mm);
      cv::Mat eia;
      renderer.render(frame, setup.method, setup.plane_mm, eia);
      cv::Mat rec = reconstructCiir(eia, renderer.display(), setup.plane_mm, &pool);
      if (!previous.empty()) {
        sum += psnrDb(rec, previous);
      }
      previous = std::move(rec);
    }
    *result = sum / (setup.frames - 1);
  }
  return out;
}

}  // namespace lenslet::sim
