// lenslet psnr: PSNR (all RGB channels) and SSIM (luma) of two images.

#include <cmath>
#include <memory>
#include <string>

#include "pipeline/camera/frame_io.h"
#include "pipeline/eval/image_metrics.h"
#include "tools/lenslet/commands.h"
#include "tools/lenslet/tool_support.h"

namespace lenslet::tool {

namespace {

struct PsnrOptions {
  std::string a;
  std::string b;
};

int runPsnr(const PsnrOptions& o) {
  const std::string cmd = "psnr";
  auto a = loadEiaImage(o.a);
  if (!a) {
    reportError(cmd, a.error().message);
    return kExitFailure;
  }
  auto b = loadEiaImage(o.b);
  if (!b) {
    reportError(cmd, b.error().message);
    return kExitFailure;
  }
  if (a->size() != b->size()) {
    reportError(cmd, fmt::format("{} is {}x{} but {} is {}x{}; compare images of one size", o.a,
                                 a->cols, a->rows, o.b, b->cols, b->rows));
    return kExitFailure;
  }
  const double psnr = psnrDb(*a, *b);
  const double ssim = ssimLuma(*a, *b);
  fmt::print("psnr_db={} ssim={:.4f}\n",
             std::isinf(psnr) ? std::string("inf") : fmt::format("{:.2f}", psnr), ssim);
  return kExitOk;
}

}  // namespace

Runner addPsnrCommand(CLI::App& app) {
  auto o = std::make_shared<PsnrOptions>();
  CLI::App* sub = app.add_subcommand("psnr", "PSNR and SSIM of two images of the same size");
  sub->add_option("a", o->a, "First image")->required();
  sub->add_option("b", o->b, "Second image (the reference)")->required();
  return [o] { return runPsnr(*o); };
}

}  // namespace lenslet::tool
