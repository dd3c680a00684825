// lenslet render: one RGB-D frame to an EIA (and optionally the mesh as PLY).

#include <cmath>
#include <filesystem>
#include <memory>
#include <string>

#include <opencv2/core.hpp>

#include "pipeline/camera/camera_file.h"
#include "pipeline/camera/frame_io.h"
#include "pipeline/io/ply_writer.h"
#include "pipeline/mesh/point_cloud.h"
#include "pipeline/render/color_sampler.h"
#include "pipeline/render/frame_renderer.h"
#include "tools/lenslet/commands.h"
#include "tools/lenslet/tool_support.h"

namespace lenslet::tool {

namespace {

struct RenderOptions {
  std::string config;
  std::string camera;
  std::string depth;
  double depth_scale = 1000.0;
  std::string color;
  std::string method;  // empty: the configuration's
  double preset_mm = std::nan("");
  std::string scale;
  std::string pickup;
  std::string tracer;
  std::string out;
  std::string panel_out;
  std::string mesh_out;
};

// Fraction of EIA pixels under the lens array that show the background.
double emptyFraction(const cv::Mat& eia, const DisplayGeometry& display,
                     const std::array<uint8_t, 3>& background_rgb) {
  size_t under = 0, empty = 0;
  const cv::Vec3b bg(background_rgb[2], background_rgb[1], background_rgb[0]);
  for (int j = 0; j < display.lensesY(); ++j) {
    for (int i = 0; i < display.lensesX(); ++i) {
      const PixelSpan c = display.columnSpan(i), r = display.rowSpan(j);
      for (int y = r.begin; y < r.end; ++y) {
        for (int x = c.begin; x < c.end; ++x) {
          ++under;
          empty += eia.at<cv::Vec3b>(y, x) == bg ? 1 : 0;
        }
      }
    }
  }
  return under ? static_cast<double>(empty) / static_cast<double>(under) : 0.0;
}

int runRender(const RenderOptions& o) {
  const std::string cmd = "render";
  auto config = loadConfigOrDefaults(o.config);
  if (!config) {
    reportError(cmd, config.error().message);
    return kExitFailure;
  }
  UnitConfig cfg = std::move(config).value();

  if (o.method == "polygon") {
    cfg.method = ModelMethod::Polygon;
  } else if (o.method == "polygon-edge") {
    cfg.method = ModelMethod::PolygonEdge;
  } else if (o.method == "polygon-outline") {
    cfg.method = ModelMethod::PolygonOutline;
  } else if (o.method == "points") {
    cfg.method = ModelMethod::Points;
  }
  if (o.scale == "fill") {
    cfg.mapping.scale = ScaleMode::Fill;
  } else if (o.scale == "paper") {
    cfg.mapping.scale = ScaleMode::Paper;
  }
  if (o.pickup == "orthoscopic") {
    cfg.render.pickup = Pickup::Orthoscopic;
  } else if (o.pickup == "direct") {
    cfg.render.pickup = Pickup::Direct;
  }
  if (o.tracer == "embree") {
    cfg.render.tracer = Tracer::Embree;
  } else if (o.tracer == "heightfield") {
    cfg.render.tracer = Tracer::HeightField;
  }
  const double central_depth = std::isnan(o.preset_mm)
                                   ? cfg.presets.at(static_cast<size_t>(cfg.start_preset)).depth_mm
                                   : o.preset_mm;

  // Refuse unwritable outputs before the work, so that nothing is half written.
  for (const auto& [path, option] :
       {std::pair{o.out, "--out"}, std::pair{o.panel_out, "--panel-out"},
        std::pair{o.mesh_out, "--mesh-out"}}) {
    if (auto ok = checkOutputPath(path, option); !ok) {
      reportError(cmd, ok.error().message);
      return kExitFailure;
    }
  }

  auto camera = loadCameraFile(o.camera);
  if (!camera) {
    reportError(cmd, camera.error().message);
    return kExitFailure;
  }
  auto frame = loadRgbdFrame(*camera, o.depth, o.depth_scale, o.color);
  if (!frame) {
    reportError(cmd, frame.error().message);
    return kExitFailure;
  }

  ThreadPool pool(cfg.render.threads);
  FrameRenderer renderer(cfg.display, cfg.mapping, cfg.mesh, cfg.render, pool);
  cv::Mat eia;
  const FrameResult result = renderer.render(*frame, cfg.method, central_depth, eia);
  if (!result.had_depth) {
    reportError(cmd, fmt::format("{}: no depth pixel lies in the working range {} .. {} mm; "
                                 "check --depth-scale or mapping.near_mm / far_mm",
                                 o.depth, cfg.mapping.near_mm, cfg.mapping.far_mm));
    return kExitFailure;
  }

  if (auto written = writeImage(o.out, eia); !written) {
    reportError(cmd, written.error().message);
    return kExitFailure;
  }
  const DisplayGeometry& display = renderer.display();
  fmt::print(
      "method={} z_c={:.1f}mm scale={:.4f} depth_scale={:.4f} anchor=({:.1f},{:.1f},{:.1f})mm\n",
      modelMethodName(cfg.method), central_depth, result.mapping.scale, result.mapping.depth_scale,
      result.mapping.anchor_mm.x, result.mapping.anchor_mm.y, result.mapping.anchor_mm.z);
  fmt::print("model: {} triangles, {} points; empty_fraction={:.4f}; {:.1f} ms\n", result.triangles,
             result.points, emptyFraction(eia, display, cfg.render.background_rgb),
             result.timings.total_ms);
  fmt::print("wrote EIA {}x{} to {}\n", eia.cols, eia.rows, o.out);

  if (!o.panel_out.empty()) {
    const auto& spec = cfg.display;
    cv::Mat panel(spec.panel_height_px, spec.panel_width_px, CV_8UC3, cv::Scalar(0, 0, 0));
    eia.copyTo(panel(cv::Rect(display.eiaOffsetX(), display.eiaOffsetY(), eia.cols, eia.rows)));
    if (auto written = writeImage(o.panel_out, panel); !written) {
      reportError(cmd, written.error().message);
      return kExitFailure;
    }
    fmt::print("wrote panel {}x{} (EIA at {},{}) to {}\n", panel.cols, panel.rows,
               display.eiaOffsetX(), display.eiaOffsetY(), o.panel_out);
  }

  if (!o.mesh_out.empty()) {
    // The points method still exports the grid mesh: it is the same model.
    const GridMesh& mesh = renderer.mesh();
    const ColorSampler color(frame->camera, frame->color, result.mapping);
    const std::vector<uint8_t> rgb = meshVertexColorsRgb(mesh, color);
    const std::vector<uint32_t> faces = mesh.keptTriangles();
    auto written = writePlyMesh(
        o.mesh_out, std::span(mesh.positions.data(), 3 * mesh.vertexCount()), rgb, faces);
    if (!written) {
      reportError(cmd, written.error().message);
      return kExitFailure;
    }
    fmt::print("wrote mesh ({} triangles, display frame, mm) to {}\n", mesh.triangleCount(),
               o.mesh_out);
  }
  return kExitOk;
}

}  // namespace

Runner addRenderCommand(CLI::App& app) {
  auto o = std::make_shared<RenderOptions>();
  CLI::App* sub = app.add_subcommand("render", "Render the EIA of one RGB-D frame");
  sub->add_option("--config", o->config, "Unit configuration (TOML); built-in defaults if omitted")
      ->check(CLI::ExistingFile);
  sub->add_option("--camera", o->camera, "Camera file (TOML) describing depth and colour cameras")
      ->required();
  sub->add_option("--depth", o->depth, "Depth image: 16-bit single-channel PNG, 0 = no depth")
      ->required();
  sub->add_option("--depth-scale", o->depth_scale, "Depth units per metre (1000 = millimetres)")
      ->check(finiteNumber(1e-6, 1e9));
  sub->add_option("--color", o->color, "Colour image: 8-bit PNG or JPEG at the camera file's size")
      ->required();
  sub->add_option("--method", o->method,
                  "Model: polygon-outline, polygon, polygon-edge or points; default: the "
                  "configuration's")
      ->check(CLI::IsMember({"polygon-outline", "polygon", "polygon-edge", "points"}));
  sub->add_option("--preset", o->preset_mm,
                  "Depth plane z_c in mm (not a preset number) for the subject's centre; "
                  "default: the configuration's start preset")
      ->check(finiteNumber(-500.0, 500.0, false));
  sub->add_option(
         "--scale", o->scale,
         "Lateral scale: fill (subject fills the array) or paper (docs/spec/optics.md §6); "
         "default: the configuration's")
      ->check(CLI::IsMember({"fill", "paper"}));
  sub->add_option("--pickup", o->pickup, "Ray model: orthoscopic (default) or direct")
      ->check(CLI::IsMember({"orthoscopic", "direct"}));
  sub->add_option("--tracer", o->tracer,
                  "Ray tracer of the polygon model: heightfield (the grid's own, faster) or "
                  "embree (the reference); default: the configuration's")
      ->check(CLI::IsMember({"embree", "heightfield"}));
  sub->add_option("--out", o->out, "Output EIA (PNG)")->required();
  sub->add_option("--panel-out", o->panel_out,
                  "Also write the whole panel image with the EIA at "
                  "its calibrated offset");
  sub->add_option("--mesh-out", o->mesh_out, "Also write the polygon model as binary PLY");
  return [o] { return runRender(*o); };
}

}  // namespace lenslet::tool
