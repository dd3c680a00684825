// lenslet eval: the source paper's evaluation (Figs. 12-14) on the simulated
// Kinect v2. For each built-in scene (and each --scene file) and depth plane,
// the subject's centre is placed at the plane, the EIAs of every method are
// built from the simulated capture, reconstructed by CIIR at the plane and
// compared with the CIIR of the ground-truth EIA (the scene's exact geometry
// and textures, same mapping). Then the silhouettes of every polygon method
// against the point cloud's footprint, on the real frames and the scenes at
// the kiosk's framing, and the flicker of each still scene.

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <map>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include <fmt/ranges.h>
#include <opencv2/core.hpp>

#include "pipeline/camera/frame_io.h"
#include "pipeline/camera/sample_frames.h"
#include "pipeline/eval/ciir.h"
#include "pipeline/eval/depth_footprint.h"
#include "pipeline/eval/image_metrics.h"
#include "pipeline/eval/silhouette_figures.h"
#include "pipeline/render/frame_renderer.h"
#include "sim/world/flicker.h"
#include "sim/world/ground_truth.h"
#include "sim/world/scene_description.h"
#include "sim/world/simulated_kinect2.h"
#include "sim/world/world_tracer.h"
#include "tools/lenslet/commands.h"
#include "tools/lenslet/eval_report.h"
#include "tools/lenslet/tool_support.h"

namespace lenslet::tool {

namespace {

struct EvalOptions {
  std::string config;
  std::string out = "out/eval";
  bool quick = false;
  uint64_t seed = 1;
  std::string sheet_scene = "multi";
  std::vector<std::string> scene_files;
  // Diagnostics: a subset of the paper's table, the camera's artefacts
  // switched off step by step, and the silhouette and flicker parts skipped.
  std::vector<std::string> only_scenes;
  std::vector<double> planes;
  std::string capture = "kinect";
  bool table_only = false;
  bool silhouettes_only = false;
};

// The capture levels of --capture, each one step further from the real
// unit: the flying pixels off, then the other random effects (axial noise,
// colour noise), then the 1 mm quantisation, then the invalidation of grazing surfaces (beyond
// 80 degrees), then every other invalidation rule too (every pixel with a
// return keeps its exact depth).
const std::vector<std::string> kCaptureLevels = {"kinect",          "no-flying",  "no-noise",
                                                 "no-quantisation", "no-grazing", "exact"};

void applyCaptureLevel(const std::string& level, sim::Kinect2SimSpec& spec) {
  const auto rank = static_cast<size_t>(
      std::find(kCaptureLevels.begin(), kCaptureLevels.end(), level) - kCaptureLevels.begin());
  if (rank >= 1) {
    spec.flying_pixels = false;
  }
  if (rank >= 2) {
    spec.axial_noise = false;
    spec.color_noise = false;
  }
  if (rank >= 3) {
    spec.noise = false;  // also the quantisation and the offset
  }
  if (rank >= 4) {
    spec.invalidate_grazing = false;
  }
  if (rank >= 5) {
    spec.edge_filter = false;
    spec.jump_filter = false;
    spec.invalidate_grazing = false;
    spec.invalidate_low_amplitude = false;
  }
}

struct MethodSpec {
  const char* name;
  ModelMethod method;
};
const MethodSpec kMethods[] = {{"points", ModelMethod::Points},
                               {"polygon", ModelMethod::Polygon},
                               {"polygon-edge", ModelMethod::PolygonEdge},
                               {"polygon-outline", ModelMethod::PolygonOutline}};

struct NamedScene {
  std::string name;
  sim::SceneDescription scene;
};

// The paper's built-in scenes, then the files (named by their own `name`,
// which must not repeat a built-in's or an earlier file's).
Result<std::vector<NamedScene>> evalScenes(const std::vector<std::string>& files) {
  std::vector<NamedScene> scenes;
  for (const std::string& name : sim::paperSceneNames()) {
    auto scene = sim::builtinScene(name);
    if (!scene) {
      return scene.error();
    }
    scenes.push_back({name, std::move(scene).value()});
  }
  for (const std::string& file : files) {
    auto scene = sim::loadSceneFile(file);
    if (!scene) {
      return scene.error().within("--scene " + file);
    }
    const std::string name =
        scene->name.empty() ? std::filesystem::path(file).stem().string() : scene->name;
    const auto builtins = sim::builtinSceneNames();
    for (const NamedScene& s : scenes) {
      if (s.name == name || std::find(builtins.begin(), builtins.end(), name) != builtins.end()) {
        return Error::configuration(fmt::format(
            "--scene {}: scene name '{}' is already taken (built-in or an earlier --scene); "
            "rename it in the file",
            file, name));
      }
    }
    scenes.push_back({name, std::move(scene).value()});
  }
  return scenes;
}

// The kiosk's framing for the silhouette figures: the subject fills the
// array, its centre at 43 mm; the polygon methods against the point cloud.
std::vector<SilhouetteRow> silhouetteRows(const std::string& source, const std::string& kind,
                                          const RgbdFrame& frame, const UnitConfig& cfg,
                                          double near_mm, double far_mm, ThreadPool& pool,
                                          const std::string& image_dir = {}) {
  MappingSpec mapping = cfg.mapping;
  mapping.anchor = AnchorMode::Auto;
  mapping.scale = ScaleMode::Fill;
  mapping.smoothing = 0.0;
  mapping.near_mm = near_mm;
  mapping.far_mm = far_mm;
  FrameRenderer renderer(cfg.display, mapping, cfg.mesh, cfg.render, pool);
  cv::Mat points;
  const FrameResult r = renderer.render(frame, ModelMethod::Points, 43.0, points);
  const cv::Mat tiles =
      depthFootprintMask(frame.depth_mm, DepthRayTable(frame.camera.depth), r.mapping, near_mm,
                         far_mm, renderer.display(), cfg.mesh);
  const cv::Vec3b background(cfg.render.background_rgb[2], cfg.render.background_rgb[1],
                             cfg.render.background_rgb[0]);
  std::vector<SilhouetteRow> rows;
  for (const MethodSpec& m : kMethods) {
    if (m.method == ModelMethod::Points) {
      continue;
    }
    cv::Mat eia;
    renderer.render(frame, m.method, 43.0, eia);
    const SilhouetteFigures f = measureSilhouettes(eia, points, renderer.display(), background);
    const SilhouetteFigures t =
        measureSilhouettesAgainstFootprint(eia, tiles, renderer.display(), background);
    rows.push_back({source, kind, m.name, f.skins, f.missing, t.skins, t.missing});
    if (!image_dir.empty()) {
      const auto dir = std::filesystem::path(image_dir);
      (void)writeImage(dir / fmt::format("silhouettes-{}-{}.png", source, m.name), eia);
      (void)writeImage(dir / fmt::format("silhouettes-{}-points.png", source), points);
      (void)writeImage(dir / fmt::format("silhouettes-{}-tiles.png", source), tiles);
    }
  }
  return rows;
}

int runEval(const EvalOptions& o) {
  const std::string cmd = "eval";
  auto config = loadConfigOrDefaults(o.config);
  if (!config) {
    reportError(cmd, config.error().message);
    return kExitFailure;
  }
  UnitConfig cfg = std::move(config).value();
  namespace fs = std::filesystem;
  std::error_code ec;
  fs::create_directories(o.out, ec);
  if (ec || !fs::is_directory(o.out)) {
    reportError(cmd, fmt::format("--out {}: cannot create the folder ({})", o.out, ec.message()));
    return kExitFailure;
  }

  // The paper's lateral scale, with the subject's centre at the plane. The
  // working range keeps the subjects (0.8 - 1.5 m) and drops the wall behind
  // them, in the capture and in the ground truth alike: with the display's
  // parallel projection the wall would show the regions the camera could
  // not see behind each object, which no capture method can fill.
  cfg.mapping.anchor = AnchorMode::Fixed;
  cfg.mapping.scale = ScaleMode::Paper;
  cfg.mapping.near_mm = 500.0;
  cfg.mapping.far_mm = 2000.0;
  const std::vector<double> planes =
      o.planes.empty() ? std::vector<double>{32.0, 43.0, 53.0} : o.planes;
  auto named_scenes = evalScenes(o.scene_files);
  if (!named_scenes) {
    reportError(cmd, named_scenes.error().message);
    return kExitFailure;
  }
  if (!o.only_scenes.empty()) {
    std::erase_if(*named_scenes, [&](const NamedScene& s) {
      return std::find(o.only_scenes.begin(), o.only_scenes.end(), s.name) == o.only_scenes.end();
    });
    if (named_scenes->empty()) {
      reportError(cmd, fmt::format("--only {}: no such scene among the evaluated ones",
                                   fmt::join(o.only_scenes, ", ")));
      return kExitFailure;
    }
  }
  std::vector<std::string> scenes;
  for (const NamedScene& s : *named_scenes) {
    scenes.push_back(s.name);
  }

  auto kinect_spec = sim::defaultKinect2SimSpec();
  if (!kinect_spec) {
    reportError(cmd, kinect_spec.error().message);
    return kExitFailure;
  }
  kinect_spec->seed = o.seed;
  applyCaptureLevel(o.capture, *kinect_spec);

  ThreadPool pool(cfg.render.threads);
  std::vector<EvalRow> rows;
  std::vector<std::vector<SheetTile>> sheet;
  const auto start = std::chrono::steady_clock::now();
  const size_t total = scenes.size() * planes.size();
  size_t done = 0;

  std::vector<SilhouetteRow> silhouettes;
  for (const NamedScene& named : *named_scenes) {
    const std::string& scene_name = named.name;
    sim::SimulatedKinect2 kinect(named.scene, *kinect_spec, pool.threadCount());
    const RgbdFrame frame = kinect.capture(0.0, 1);
    // The kiosk's range, which drops the wall behind the subject.
    if (!o.table_only) {
      for (SilhouetteRow& r : silhouetteRows(scene_name, "scene", frame, cfg, 500.0, 2000.0, pool,
                                             o.quick ? std::string() : o.out)) {
        silhouettes.push_back(std::move(r));
      }
    }
    if (o.silhouettes_only) {
      continue;
    }
    const sim::WorldTracer& world = kinect.world();  // the scene at the capture's time
    cfg.mapping.fixed_anchor_mm = world.subjectCentre();
    FrameRenderer renderer(cfg.display, cfg.mapping, cfg.mesh, cfg.render, pool);
    const bool make_sheet = scene_name == o.sheet_scene;
    std::vector<SheetTile> eia_row;

    for (double z : planes) {
      std::map<std::string, cv::Mat> eias;
      DisplayMapping mapping;
      for (const MethodSpec& m : kMethods) {
        cv::Mat eia;
        const FrameResult r = renderer.render(frame, m.method, z, eia);
        mapping = r.mapping;
        eias[m.name] = eia;
      }
      const cv::Mat truth_eia =
          sim::renderGroundTruthEia(world, renderer.display(), mapping, cfg.render, pool,
                                    cfg.mapping.near_mm, cfg.mapping.far_mm);
      const cv::Mat truth = reconstructCiir(truth_eia, renderer.display(), z, &pool);
      const cv::Mat visible_eia = sim::renderGroundTruthEia(
          world, renderer.display(), mapping, cfg.render, pool, cfg.mapping.near_mm,
          cfg.mapping.far_mm, sim::GroundTruth::CameraVisible);
      const cv::Mat visible = reconstructCiir(visible_eia, renderer.display(), z, &pool);
      const cv::Mat measured_eia = sim::renderGroundTruthEia(
          world, renderer.display(), mapping, cfg.render, pool, cfg.mapping.near_mm,
          cfg.mapping.far_mm, sim::GroundTruth::CameraMeasured, kinect_spec->max_incidence_deg);
      const cv::Mat measured = reconstructCiir(measured_eia, renderer.display(), z, &pool);
      std::vector<SheetTile> ciir_row;
      ciir_row.push_back({fmt::format("ground truth, CIIR {:g} mm", z), truth});
      if (!o.quick) {
        for (const auto& [what, image] :
             {std::pair{"truth-eia", truth_eia}, std::pair{"truth-ciir", truth},
              std::pair{"visible-eia", visible_eia}, std::pair{"visible-ciir", visible},
              std::pair{"measured-eia", measured_eia}, std::pair{"measured-ciir", measured}}) {
          const fs::path file =
              fs::path(o.out) / fmt::format("{}-{:g}mm-{}.png", scene_name, z, what);
          if (auto s = writeImage(file, image); !s) {
            reportError(cmd, s.error().message);
            return kExitFailure;
          }
        }
      }
      for (const MethodSpec& m : kMethods) {
        const cv::Mat rec = reconstructCiir(eias[m.name], renderer.display(), z, &pool);
        rows.push_back({scene_name, z, m.name, psnrDb(rec, truth), ssimLuma(rec, truth), "full"});
        rows.push_back({scene_name, z, m.name, psnrDb(rec, visible), ssimLuma(rec, visible),
                        "camera_visible"});
        rows.push_back({scene_name, z, m.name, psnrDb(rec, measured), ssimLuma(rec, measured),
                        "camera_measured"});
        ciir_row.push_back({fmt::format("{}, CIIR {:g} mm", m.name, z), rec});
        if (!o.quick) {
          for (const auto& [what, image] :
               {std::pair{"eia", eias[m.name]}, std::pair{"ciir", rec}}) {
            const fs::path file =
                fs::path(o.out) / fmt::format("{}-{:g}mm-{}-{}.png", scene_name, z, m.name, what);
            if (auto s = writeImage(file, image); !s) {
              reportError(cmd, s.error().message);
              return kExitFailure;
            }
          }
        }
      }
      if (make_sheet) {
        if (z == 43.0) {
          eia_row.push_back({"ground-truth EIA (43 mm)", truth_eia});
          for (const MethodSpec& m : kMethods) {
            eia_row.push_back({fmt::format("{} EIA (43 mm)", m.name), eias[m.name]});
          }
        }
        sheet.push_back(std::move(ciir_row));
      }
      ++done;
      const double elapsed =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      // Three rows per method: full, camera_visible, camera_measured.
      const EvalRow* r = &rows[rows.size() - 12];
      fmt::print(stderr,
                 "eval [{}/{}] {} {:g} mm: points {:.1f} dB, polygon {:.1f} dB, polygon-edge "
                 "{:.1f} dB, polygon-outline {:.1f} dB; camera-visible reference {:.1f} / {:.1f} / "
                 "{:.1f} / {:.1f} dB; camera-measured reference {:.1f} / {:.1f} / {:.1f} / {:.1f} "
                 "dB ({:.0f} s)\n",
                 done, total, scene_name, z, r[0].psnr_db, r[3].psnr_db, r[6].psnr_db, r[9].psnr_db,
                 r[1].psnr_db, r[4].psnr_db, r[7].psnr_db, r[10].psnr_db, r[2].psnr_db,
                 r[5].psnr_db, r[8].psnr_db, r[11].psnr_db, elapsed);
    }
    if (make_sheet) {
      sheet.insert(sheet.begin(), std::move(eia_row));
    }
  }

  // The other built-in scenes (the kiosk's visitor): silhouettes only, the
  // paper's table keeps its three.
  for (const std::string& name :
       o.table_only ? std::vector<std::string>{} : sim::builtinSceneNames()) {
    const auto paper = sim::paperSceneNames();
    if (std::find(paper.begin(), paper.end(), name) != paper.end()) {
      continue;
    }
    auto scene = sim::builtinScene(name);
    if (!scene) {
      reportError(cmd, scene.error().message);
      return kExitFailure;
    }
    sim::SimulatedKinect2 kinect(*scene, *kinect_spec, pool.threadCount());
    const RgbdFrame frame = kinect.capture(0.0, 1);
    for (SilhouetteRow& r : silhouetteRows(name, "scene", frame, cfg, 500.0, 2000.0, pool,
                                           o.quick ? std::string() : o.out)) {
      silhouettes.push_back(std::move(r));
    }
  }

  // Silhouettes of the real frames, over the camera's whole range (what
  // stands behind the subject included). A frame that is not installed is
  // left out with a note.
  for (const SampleFrame& s : o.table_only ? std::span<const SampleFrame>{} : sampleFrames()) {
    auto frame = loadSampleFrame(s);
    if (!frame) {
      fmt::print(stderr, "eval: {}, ignoring\n", frame.error().message);
      continue;
    }
    for (SilhouetteRow& r : silhouetteRows(s.name, "real frame", *frame, cfg, 500.0, 4500.0, pool,
                                           o.quick ? std::string() : o.out)) {
      silhouettes.push_back(std::move(r));
    }
  }
  for (const SilhouetteRow& r : silhouettes) {
    fmt::print(stderr,
               "eval silhouettes {} {}: skins {:.2f} %, missing {:.2f} %; against the depth "
               "pixels' tiles: skins {:.2f} %, missing {:.2f} %\n",
               r.source, r.method, 100.0 * r.skins, 100.0 * r.missing, 100.0 * r.tile_skins,
               100.0 * r.tile_missing);
  }

  // Steadiness: each scene frozen, filmed again and again, at the start
  // preset with the unit's depth filter.
  std::vector<FlickerRow> flicker;
  for (const NamedScene& named :
       o.table_only || o.silhouettes_only ? std::vector<NamedScene>{} : *named_scenes) {
    const std::string& scene_name = named.name;
    const sim::SceneDescription* scene = &named.scene;
    sim::FlickerSetup setup{cfg.display,
                            cfg.mapping,
                            cfg.mesh,
                            cfg.render,
                            ModelMethod::Polygon,
                            cfg.presets.at(static_cast<size_t>(cfg.start_preset)).depth_mm,
                            o.quick ? 3 : 8};
    setup.mapping.anchor = AnchorMode::Auto;  // the scene's subject centre
    const sim::Flicker f = sim::measureFlicker(*scene, *kinect_spec, setup, cfg.depth_filter, pool);
    flicker.push_back({scene_name, f.filtered_db, f.unfiltered_db});
    fmt::print(stderr, "eval flicker {}: {:.1f} dB (unfiltered {:.1f} dB)\n", scene_name,
               f.filtered_db, f.unfiltered_db);
  }

  const auto allPlots = [](const std::vector<EvalRow>& all) {
    cv::Mat plot;
    cv::vconcat(
        std::vector<cv::Mat>{plotResults(rowsOf(all, "full")),
                             plotResults(rowsOf(all, "camera_visible"),
                                         "PSNR (dB) of CIIR vs the camera-visible ground truth"),
                             plotResults(rowsOf(all, "camera_measured"),
                                         "PSNR (dB) of CIIR vs the camera-measured ground truth")},
        plot);
    return plot;
  };
  const fs::path out(o.out);
  const std::string settings = fmt::format(
      "Scenes: {}; simulated Kinect v2 (seed {}); planes 32 / 43 / 53 mm; paper's lateral "
      "scale; {} x {} lenses, {} x {} px EIA; orthoscopic pickup.",
      fmt::join(scenes, ", "), o.seed, cfg.display.lenses_x, cfg.display.lenses_y,
      DisplayGeometry(cfg.display).eiaWidth(), DisplayGeometry(cfg.display).eiaHeight());
  for (const Status& s :
       {writeResultsCsv(out / "results.csv", rows),
        writeSilhouettesCsv(out / "silhouettes.csv", silhouettes),
        writeResultsMarkdown(out / "results.md", rows, flicker, silhouettes, settings),
        writeImage(out / "psnr.png", allPlots(rows))}) {
    if (!s) {
      reportError(cmd, s.error().message);
      return kExitFailure;
    }
  }
  if (!sheet.empty()) {
    if (auto s = writeImage(out / fmt::format("contact-sheet-{}.png", o.sheet_scene),
                            contactSheet(sheet, 300,
                                         fmt::format("scene '{}': EIAs and CIIR at 32 / 43 / 53 mm",
                                                     o.sheet_scene)));
        !s) {
      reportError(cmd, s.error().message);
      return kExitFailure;
    }
  }
  fmt::print("wrote results.csv, silhouettes.csv, results.md, psnr.png{} to {}\n",
             sheet.empty() ? "" : fmt::format(", contact-sheet-{}.png", o.sheet_scene), o.out);
  return kExitOk;
}

}  // namespace

Runner addEvalCommand(CLI::App& app) {
  auto o = std::make_shared<EvalOptions>();
  CLI::App* sub = app.add_subcommand(
      "eval", "Reproduce the paper's PSNR evaluation (Figs. 12-14) on the simulated Kinect v2");
  sub->add_option("--config", o->config, "Unit configuration (TOML); built-in defaults if omitted")
      ->check(CLI::ExistingFile);
  sub->add_option("--out", o->out, "Output folder (created if missing)");
  sub->add_flag("--quick", o->quick, "Reduced run for CI (no per-method EIA files)");
  sub->add_option("--seed", o->seed, "Seed of the simulated camera's noise");
  sub->add_option("--sheet-scene", o->sheet_scene, "Scene of the contact sheet")
      ->check(CLI::IsMember(sim::builtinSceneNames()));
  sub->add_option("--scene", o->scene_files,
                  "Also evaluate this scene file (sim/scenes format; meshes from PLY/OBJ); "
                  "repeatable")
      ->check(CLI::ExistingFile);
  sub->add_option("--only", o->only_scenes,
                  "Diagnostics: evaluate only this scene (built-in or --scene name); repeatable");
  sub->add_option("--plane", o->planes, "Diagnostics: only this depth plane (mm); repeatable")
      ->check(CLI::Range(1.0, 500.0));
  sub->add_option(
         "--capture", o->capture,
         "Diagnostics: the simulated camera's artefacts: kinect (all), no-flying (no flying "
         "pixels), no-noise (and no axial or colour noise), no-quantisation (and no 1 mm steps), "
         "no-grazing (and no invalidation of grazing surfaces), exact (and no "
         "invalidation: every return keeps its exact depth)")
      ->check(CLI::IsMember(kCaptureLevels));
  sub->add_flag("--table-only", o->table_only,
                "Diagnostics: only the PSNR table (no silhouettes, no flicker)");
  sub->add_flag("--silhouettes-only", o->silhouettes_only,
                "Diagnostics: only the silhouette figures (no PSNR table, no flicker)")
      ->excludes("--table-only");
  return [o] { return runEval(*o); };
}

}  // namespace lenslet::tool
