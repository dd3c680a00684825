// lenslet eval: the source paper's evaluation (Figs. 12-14) on the simulated
// Kinect v2. For each built-in scene and depth plane, the subject's centre
// is placed at the plane, the EIAs of every method are built from the
// simulated capture, reconstructed by CIIR at the plane and compared with the
// CIIR of the ground-truth EIA (the scene's exact geometry and textures,
// same mapping).

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <fmt/ranges.h>
#include <opencv2/core.hpp>

#include "pipeline/camera/frame_io.h"
#include "pipeline/eval/ciir.h"
#include "pipeline/eval/image_metrics.h"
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
};

struct MethodSpec {
  const char* name;
  ModelMethod method;
};
const MethodSpec kMethods[] = {{"points", ModelMethod::Points},
                               {"polygon", ModelMethod::Polygon},
                               {"polygon-edge", ModelMethod::PolygonEdge}};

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
  const std::vector<double> planes = {32.0, 43.0, 53.0};
  std::vector<std::string> scenes = sim::builtinSceneNames();

  auto kinect_spec = sim::defaultKinect2SimSpec();
  if (!kinect_spec) {
    reportError(cmd, kinect_spec.error().message);
    return kExitFailure;
  }
  kinect_spec->seed = o.seed;

  ThreadPool pool(cfg.render.threads);
  std::vector<EvalRow> rows;
  std::vector<std::vector<SheetTile>> sheet;
  const auto start = std::chrono::steady_clock::now();
  const size_t total = scenes.size() * planes.size();
  size_t done = 0;

  for (const std::string& scene_name : scenes) {
    auto scene = sim::builtinScene(scene_name);
    if (!scene) {
      reportError(cmd, scene.error().message);
      return kExitFailure;
    }
    sim::SimulatedKinect2 kinect(*scene, *kinect_spec, pool.threadCount());
    const RgbdFrame frame = kinect.capture(0.0, 1);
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
      std::vector<SheetTile> ciir_row;
      ciir_row.push_back({fmt::format("ground truth, CIIR {:g} mm", z), truth});
      for (const MethodSpec& m : kMethods) {
        const cv::Mat rec = reconstructCiir(eias[m.name], renderer.display(), z, &pool);
        rows.push_back({scene_name, z, m.name, psnrDb(rec, truth), ssimLuma(rec, truth), "full"});
        rows.push_back({scene_name, z, m.name, psnrDb(rec, visible), ssimLuma(rec, visible),
                        "camera_visible"});
        ciir_row.push_back({fmt::format("{}, CIIR {:g} mm", m.name, z), rec});
        if (!o.quick) {
          const fs::path file =
              fs::path(o.out) / fmt::format("{}-{:g}mm-{}-eia.png", scene_name, z, m.name);
          if (auto s = writeImage(file, eias[m.name]); !s) {
            reportError(cmd, s.error().message);
            return kExitFailure;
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
      const EvalRow* r = &rows[rows.size() - 6];  // full, visible for each method
      fmt::print(stderr,
                 "eval [{}/{}] {} {:g} mm: points {:.1f} dB, polygon {:.1f} dB, polygon-edge "
                 "{:.1f} dB; camera-visible reference {:.1f} / {:.1f} / {:.1f} dB ({:.0f} s)\n",
                 done, total, scene_name, z, r[0].psnr_db, r[2].psnr_db, r[4].psnr_db, r[1].psnr_db,
                 r[3].psnr_db, r[5].psnr_db, elapsed);
    }
    if (make_sheet) {
      sheet.insert(sheet.begin(), std::move(eia_row));
    }
  }

  // Steadiness: each scene frozen, filmed again and again, at the start
  // preset with the unit's depth filter.
  std::vector<FlickerRow> flicker;
  for (const std::string& scene_name : scenes) {
    auto scene = sim::builtinScene(scene_name);
    if (!scene) {
      reportError(cmd, scene.error().message);
      return kExitFailure;
    }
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

  const auto bothPlots = [](const std::vector<EvalRow>& all) {
    cv::Mat plot;
    cv::vconcat(plotResults(rowsOf(all, "full")),
                plotResults(rowsOf(all, "camera_visible"),
                            "PSNR (dB) of CIIR vs the camera-visible ground truth"),
                plot);
    return plot;
  };
  const fs::path out(o.out);
  const std::string settings = fmt::format(
      "Scenes: built-in {}; simulated Kinect v2 (seed {}); planes 32 / 43 / 53 mm; paper's lateral "
      "scale; {} x {} lenses, {} x {} px EIA; orthoscopic pickup.",
      fmt::join(scenes, ", "), o.seed, cfg.display.lenses_x, cfg.display.lenses_y,
      DisplayGeometry(cfg.display).eiaWidth(), DisplayGeometry(cfg.display).eiaHeight());
  for (const Status& s : {writeResultsCsv(out / "results.csv", rows),
                          writeResultsMarkdown(out / "results.md", rows, flicker, settings),
                          writeImage(out / "psnr.png", bothPlots(rows))}) {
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
  fmt::print("wrote results.csv, results.md, psnr.png{} to {}\n",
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
  return [o] { return runEval(*o); };
}

}  // namespace lenslet::tool
