#include "sim/hal/kinect2_generator.h"

#include <algorithm>
#include <filesystem>

#include "hal/settings_reader.h"

namespace lenslet::sim {

Kinect2FrameGenerator::Kinect2FrameGenerator(const SceneDescription& scene, Kinect2SimSpec spec,
                                             int threads)
    : kinect_(scene, std::move(spec), threads) {}

Result<std::unique_ptr<FrameGenerator>> Kinect2FrameGenerator::create(
    const hal::BackendContext& ctx) {
  hal::SettingsReader settings(ctx);
  std::string scene_name = "basic";
  std::string camera_file;
  int64_t seed = 1;
  bool noise = true;
  bool render_color = true;
  settings.text("scene", scene_name);
  settings.text("camera_file", camera_file);
  settings.integer("seed", int64_t{0}, int64_t{1} << 62, seed);
  settings.boolean("noise", noise);
  settings.boolean("render_color", render_color);
  if (auto ok = settings.finish(); !ok) {
    return ok.error();
  }

  const auto builtin = builtinSceneNames();
  Result<SceneDescription> scene =
      std::find(builtin.begin(), builtin.end(), scene_name) != builtin.end()
          ? builtinScene(scene_name)
          : loadSceneFile(std::filesystem::path(scene_name).is_absolute()
                              ? std::filesystem::path(scene_name)
                              : ctx.base_dir / scene_name);
  if (!scene) {
    return scene.error();
  }
  Result<Kinect2SimSpec> spec =
      camera_file.empty()
          ? defaultKinect2SimSpec()
          : kinect2SimSpecFromCameraFile(std::filesystem::path(camera_file).is_absolute()
                                             ? std::filesystem::path(camera_file)
                                             : ctx.base_dir / camera_file);
  if (!spec) {
    return spec.error();
  }
  spec->seed = static_cast<uint64_t>(seed);
  spec->noise = noise;
  spec->render_color = render_color;
  return std::unique_ptr<FrameGenerator>(
      std::make_unique<Kinect2FrameGenerator>(*scene, std::move(spec).value()));
}

RgbdFrame Kinect2FrameGenerator::generate(int64_t t_ns, uint64_t sequence) {
  return kinect_.capture(static_cast<double>(t_ns) * 1e-9, sequence);
}

}  // namespace lenslet::sim
