#pragma once
// The written results of `lenslet eval`: CSV, a Markdown table laid out like
// the source paper's Fig. 14 with its values beside ours, a bar plot and a
// contact sheet of EIAs and reconstructions.

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "pipeline/core/result.h"

namespace lenslet::tool {

struct EvalRow {
  std::string scene;    // basic, complicated, multi
  double plane_mm = 0;  // 32, 43, 53
  std::string method;   // points, polygon, polygon-edge, polygon-outline
  double psnr_db = 0;
  double ssim = 0;
  // The ground truth compared against: "full" (the whole scene) or
  // "camera_visible" (only what the camera sees from its centre) or
  // "camera_measured" (of that, what it sees within its grazing limit).
  std::string reference = "full";
};

// The rows of one reference.
std::vector<EvalRow> rowsOf(const std::vector<EvalRow>& rows, const std::string& reference);

// The paper's Fig. 14 values (dB) for its three objects, in the order of our
// built-in scenes; nullopt for methods the paper did not measure.
std::optional<double> paperPsnr(const std::string& scene, double plane_mm,
                                const std::string& method);

// How steady a still scene is: mean PSNR between consecutive CIIRs at the
// start preset, with the temporal depth filter and without.
struct FlickerRow {
  std::string scene;
  double filtered_db = 0;
  double unfiltered_db = 0;
};

// Silhouettes of one model against the point cloud's footprint
// (pipeline/eval/silhouette_figures.h), fractions 0 .. 1.
struct SilhouetteRow {
  std::string source;  // a real frame's folder or a scene's name
  std::string kind;    // "real frame" or "scene"
  std::string method;  // polygon, polygon-edge, polygon-outline
  double skins = 0;
  double missing = 0;
  // The same against the depth pixels' own tiles (measureSilhouettesAgainstFootprint).
  double tile_skins = 0;
  double tile_missing = 0;
};

Status writeResultsCsv(const std::filesystem::path& path, const std::vector<EvalRow>& rows);
// Also states each scene's flicker as `flicker <scene>: <value> dB`.
// Header: source,kind,method,skins_percent,missing_percent,tile_skins_percent,
// tile_missing_percent.
Status writeSilhouettesCsv(const std::filesystem::path& path,
                           const std::vector<SilhouetteRow>& rows);
// Also has the silhouette table, each row marked against the goal (at most
// 0.5 % skins and 3 % missing).
Status writeResultsMarkdown(const std::filesystem::path& path, const std::vector<EvalRow>& rows,
                            const std::vector<FlickerRow>& flicker,
                            const std::vector<SilhouetteRow>& silhouettes,
                            const std::string& settings);
// Grouped bars per (scene, plane), one colour per method, the paper's values
// as ticks.
cv::Mat plotResults(
    const std::vector<EvalRow>& rows,
    const std::string& title = "PSNR (dB) of CIIR vs ground truth; ticks: the paper's values");

struct SheetTile {
  std::string label;
  cv::Mat image;  // CV_8UC3
};
// Rows of labelled tiles, each scaled to tile_px wide.
cv::Mat contactSheet(const std::vector<std::vector<SheetTile>>& rows, int tile_px,
                     const std::string& title);

}  // namespace lenslet::tool
