// lenslet ciir: numerical reconstruction of an EIA on a plane at distance z.

#include <memory>
#include <string>

#include "pipeline/camera/frame_io.h"
#include "pipeline/eval/ciir.h"
#include "pipeline/render/thread_pool.h"
#include "tools/lenslet/commands.h"
#include "tools/lenslet/tool_support.h"

namespace lenslet::tool {

namespace {

struct CiirOptions {
  std::string config;
  std::string eia;
  double z_mm = 0;
  std::string out;
};

int runCiir(const CiirOptions& o) {
  const std::string cmd = "ciir";
  auto config = loadConfigOrDefaults(o.config);
  if (!config) {
    reportError(cmd, config.error().message);
    return kExitFailure;
  }
  if (auto ok = checkOutputPath(o.out, "--out"); !ok) {
    reportError(cmd, ok.error().message);
    return kExitFailure;
  }
  const DisplayGeometry display(config->display);
  auto eia = loadEiaImage(o.eia);
  if (!eia) {
    reportError(cmd, eia.error().message);
    return kExitFailure;
  }
  if (eia->cols != display.eiaWidth() || eia->rows != display.eiaHeight()) {
    reportError(cmd, fmt::format("{}: the EIA is {}x{} px but the configuration's lens array "
                                 "needs {}x{} px ({} x {} lenses)",
                                 o.eia, eia->cols, eia->rows, display.eiaWidth(),
                                 display.eiaHeight(), display.lensesX(), display.lensesY()));
    return kExitFailure;
  }
  ThreadPool pool(config->render.threads);
  const cv::Mat image = reconstructCiir(*eia, display, o.z_mm, &pool);
  if (auto written = writeImage(o.out, image); !written) {
    reportError(cmd, written.error().message);
    return kExitFailure;
  }
  fmt::print("wrote CIIR at z={:.1f}mm ({}x{}) to {}\n", o.z_mm, image.cols, image.rows, o.out);
  return kExitOk;
}

}  // namespace

Runner addCiirCommand(CLI::App& app) {
  auto o = std::make_shared<CiirOptions>();
  CLI::App* sub = app.add_subcommand("ciir", "Reconstruct an EIA numerically at distance z");
  sub->add_option("--config", o->config, "Unit configuration (TOML); built-in defaults if omitted")
      ->check(CLI::ExistingFile);
  sub->add_option("--eia", o->eia, "EIA image (PNG) rendered for this configuration")->required();
  sub->add_option("--z", o->z_mm, "Reconstruction distance in front of the lens array, mm")
      ->required()
      ->check(finiteNumber(0.1, 1000.0));
  sub->add_option("--out", o->out, "Output image (PNG)")->required();
  return [o] { return runCiir(*o); };
}

}  // namespace lenslet::tool
