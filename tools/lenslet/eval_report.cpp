#include "tools/lenslet/eval_report.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <fstream>
#include <iterator>
#include <map>

#include <fmt/core.h>
#include <opencv2/imgproc.hpp>

namespace lenslet::tool {

namespace {

const std::vector<std::string> kMethods = {"points", "polygon", "polygon-edge", "polygon-outline"};
constexpr double kSkinsGoal = 0.005;
constexpr double kMissingGoal = 0.03;

// BGR colours per method for the plot.
cv::Scalar methodColor(const std::string& method) {
  if (method == "points") {
    return {60, 60, 220};
  }
  if (method == "polygon") {
    return {200, 120, 30};
  }
  if (method == "polygon-edge") {
    return {60, 170, 60};
  }
  return {170, 60, 170};
}

std::vector<std::string> scenesOf(const std::vector<EvalRow>& rows) {
  std::vector<std::string> scenes;
  for (const auto& r : rows) {
    if (std::find(scenes.begin(), scenes.end(), r.scene) == scenes.end()) {
      scenes.push_back(r.scene);
    }
  }
  return scenes;
}

std::vector<double> planesOf(const std::vector<EvalRow>& rows) {
  std::vector<double> planes;
  for (const auto& r : rows) {
    if (std::find(planes.begin(), planes.end(), r.plane_mm) == planes.end()) {
      planes.push_back(r.plane_mm);
    }
  }
  std::sort(planes.begin(), planes.end());
  return planes;
}

const EvalRow* find(const std::vector<EvalRow>& rows, const std::string& scene, double plane,
                    const std::string& method) {
  for (const auto& r : rows) {
    if (r.scene == scene && r.plane_mm == plane && r.method == method) {
      return &r;
    }
  }
  return nullptr;
}

Status writeText(const std::filesystem::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  if (!out) {
    return Error::io(fmt::format("cannot create {}", path.string()));
  }
  out << text;
  if (!out.flush()) {
    return Error::io(fmt::format("writing {} failed", path.string()));
  }
  return Ok{};
}

}  // namespace

std::optional<double> paperPsnr(const std::string& scene, double plane_mm,
                                const std::string& method) {
  // Fig. 14 of the paper: three objects from simple to complex, planes 32,
  // 43, 53 mm. Polygon (b): 21.2 22.1 23.0 / 21.9 22.2 23.0 / 21.8 22.6 22.9;
  // point cloud (a): 18.3 18.7 19.2 / 18.1 18.4 19.8 / 17.9 18.3 19.6.
  static const std::map<std::string, int> kScene = {{"basic", 0}, {"complicated", 1}, {"multi", 2}};
  static const double kPolygon[3][3] = {{21.2, 22.1, 23.0}, {21.9, 22.2, 23.0}, {21.8, 22.6, 22.9}};
  static const double kPoints[3][3] = {{18.3, 18.7, 19.2}, {18.1, 18.4, 19.8}, {17.9, 18.3, 19.6}};
  const auto s = kScene.find(scene);
  int p = -1;
  for (int k = 0; k < 3; ++k) {
    if (std::abs(plane_mm - std::array{32.0, 43.0, 53.0}[static_cast<size_t>(k)]) < 1e-6) {
      p = k;
    }
  }
  if (s == kScene.end() || p < 0) {
    return std::nullopt;
  }
  if (method == "polygon") {
    return kPolygon[p][s->second];
  }
  if (method == "points") {
    return kPoints[p][s->second];
  }
  return std::nullopt;
}

std::vector<EvalRow> rowsOf(const std::vector<EvalRow>& rows, const std::string& reference) {
  std::vector<EvalRow> out;
  std::copy_if(rows.begin(), rows.end(), std::back_inserter(out),
               [&](const EvalRow& r) { return r.reference == reference; });
  return out;
}

Status writeResultsCsv(const std::filesystem::path& path, const std::vector<EvalRow>& rows) {
  std::string text = "scene,plane_mm,method,psnr_db,ssim,reference\n";
  for (const auto& r : rows) {
    text += fmt::format("{},{:g},{},{:.3f},{:.4f},{}\n", r.scene, r.plane_mm, r.method, r.psnr_db,
                        r.ssim, r.reference);
  }
  return writeText(path, text);
}

Status writeSilhouettesCsv(const std::filesystem::path& path,
                           const std::vector<SilhouetteRow>& rows) {
  std::string text =
      "source,kind,method,skins_percent,missing_percent,tile_skins_percent,tile_missing_percent\n";
  for (const auto& r : rows) {
    text += fmt::format("{},{},{},{:.3f},{:.3f},{:.3f},{:.3f}\n", r.source, r.kind, r.method,
                        100.0 * r.skins, 100.0 * r.missing, 100.0 * r.tile_skins,
                        100.0 * r.tile_missing);
  }
  return writeText(path, text);
}

Status writeResultsMarkdown(const std::filesystem::path& path, const std::vector<EvalRow>& all_rows,
                            const std::vector<FlickerRow>& flicker,
                            const std::vector<SilhouetteRow>& silhouettes,
                            const std::string& settings) {
  const std::vector<EvalRow> rows = rowsOf(all_rows, "full");
  std::string md = "# Lenslet evaluation: PSNR of CIIR reconstructions (Fig. 14 layout)\n\n";
  md += settings + "\n\n";
  md +=
      "PSNR in dB against the CIIR of the ground-truth EIA at the same plane; the paper's value "
      "in brackets where it measured one. SSIM (luma) after the slash.\n\n";
  const auto scenes = scenesOf(rows);
  const auto planes = planesOf(rows);
  for (const auto& method : kMethods) {
    md += fmt::format("## {}\n\n| plane |", method);
    for (const auto& s : scenes) {
      md += fmt::format(" {} |", s);
    }
    md += "\n|---|";
    for (size_t k = 0; k < scenes.size(); ++k) {
      md += "---|";
    }
    md += "\n";
    for (double z : planes) {
      md += fmt::format("| {:g} mm |", z);
      for (const auto& s : scenes) {
        const EvalRow* r = find(rows, s, z, method);
        if (r == nullptr) {
          md += " - |";
          continue;
        }
        const auto paper = paperPsnr(s, z, method);
        md += paper ? fmt::format(" {:.1f} ({:.1f}) / {:.3f} |", r->psnr_db, *paper, r->ssim)
                    : fmt::format(" {:.1f} / {:.3f} |", r->psnr_db, r->ssim);
      }
      md += "\n";
    }
    md += "\n";
  }
  // The paper's polygon (its own difference beside), and the kiosk's model.
  for (const std::string model : {"polygon", "polygon-outline"}) {
    md += fmt::format("## {} minus point cloud (dB)\n\n| plane |", model);
    for (const auto& s : scenes) {
      md += fmt::format(" {} |", s);
    }
    md += "\n|---|";
    for (size_t k = 0; k < scenes.size(); ++k) {
      md += "---|";
    }
    md += "\n";
    for (double z : planes) {
      md += fmt::format("| {:g} mm |", z);
      for (const auto& s : scenes) {
        const EvalRow* poly = find(rows, s, z, model);
        const EvalRow* pts = find(rows, s, z, "points");
        const auto pp = paperPsnr(s, z, "polygon");
        const auto pc = paperPsnr(s, z, "points");
        if (poly == nullptr || pts == nullptr) {
          md += " - |";
        } else if (pp && pc && model == "polygon") {
          md += fmt::format(" {:+.1f} (paper {:+.1f}) |", poly->psnr_db - pts->psnr_db, *pp - *pc);
        } else {
          md += fmt::format(" {:+.1f} |", poly->psnr_db - pts->psnr_db);
        }
      }
      md += "\n";
    }
    md += "\n";
  }
  struct CameraReference {
    const char* name;
    const char* heading;
    const char* text;
  };
  for (const CameraReference& ref :
       {CameraReference{"camera_visible", "Against what the camera sees",
                        "the ground truth restricted to the surface points the camera sees from "
                        "its centre"},
        CameraReference{"camera_measured", "Against what the camera measures",
                        "the camera-visible ground truth without the surfaces the camera sees "
                        "beyond its grazing limit (80 degrees), where it measures no depth: what "
                        "a capture could hold at best"}}) {
    const std::vector<EvalRow> visible = rowsOf(all_rows, ref.name);
    if (visible.empty()) {
      continue;
    }
    md += fmt::format(
        "\n## {} (reference {})\n\nThe same CIIRs against {}. PSNR in dB / "
        "SSIM.\n\n| plane | method |",
        ref.heading, ref.name, ref.text);
    for (const auto& s : scenesOf(visible)) {
      md += fmt::format(" {} |", s);
    }
    md += "\n|---|---|";
    for (size_t k = 0; k < scenesOf(visible).size(); ++k) {
      md += "---|";
    }
    md += "\n";
    for (double z : planesOf(visible)) {
      for (const auto& method : kMethods) {
        md += fmt::format("| {:g} mm | {} |", z, method);
        for (const auto& s : scenesOf(visible)) {
          const EvalRow* r = find(visible, s, z, method);
          md += r ? fmt::format(" {:.1f} / {:.3f} |", r->psnr_db, r->ssim) : std::string(" - |");
        }
        md += "\n";
      }
    }
  }
  if (!silhouettes.empty()) {
    md += fmt::format(
        "\n## Silhouettes\n\nAt the kiosk's framing (the subject fills the array, its centre at "
        "43 mm), each polygon model's EIA against the capture's footprint, by two measures. "
        "Points (the issue's): skins = % of the model's lit pixels outside the point cloud's "
        "footprint dilated by 3 px, missing = % of that footprint closed by 5 px left unlit. "
        "Tiles: the same against each valid depth pixel's own square projected through every "
        "lens, with 1 px of tolerance (dilated for skins, eroded for missing, no closing). Goal: "
        "at most {:g} % skins and {:g} % missing.\n\n"
        "| source | kind | method | skins % | missing % | goal | tile skins % | tile missing % | "
        "goal (tiles) |\n| --- | --- | --- | --- | --- | --- | --- | --- | --- |\n",
        100.0 * kSkinsGoal, 100.0 * kMissingGoal);
    const auto met = [](double skins, double missing) {
      return skins <= kSkinsGoal && missing <= kMissingGoal ? "met" : "missed";
    };
    for (const SilhouetteRow& r : silhouettes) {
      md += fmt::format("| {} | {} | {} | {:.2f} | {:.2f} | {} | {:.2f} | {:.2f} | {} |\n",
                        r.source, r.kind, r.method, 100.0 * r.skins, 100.0 * r.missing,
                        met(r.skins, r.missing), 100.0 * r.tile_skins, 100.0 * r.tile_missing,
                        met(r.tile_skins, r.tile_missing));
    }
  }
  if (!flicker.empty()) {
    md +=
        "\n## Steadiness\n\nA still scene filmed again and again (only the camera's noise "
        "changes): mean PSNR between consecutive polygon CIIRs at the start preset, with the "
        "temporal depth filter (unfiltered in brackets). Higher is steadier.\n\n";
    for (const FlickerRow& f : flicker) {
      md += fmt::format("flicker {}: {:.1f} dB (unfiltered {:.1f} dB)\n", f.scene, f.filtered_db,
                        f.unfiltered_db);
    }
  }
  return writeText(path, md);
}

cv::Mat plotResults(const std::vector<EvalRow>& rows, const std::string& title) {
  const auto scenes = scenesOf(rows);
  const auto planes = planesOf(rows);
  const int groups = static_cast<int>(scenes.size() * planes.size());
  const int bar_w = 22, gap = 26, left = 70, right = 30, top = 60, bottom = 110, height = 420;
  const int group_w = static_cast<int>(kMethods.size()) * bar_w + gap;
  const int width = left + right + std::max(1, groups) * group_w;
  cv::Mat img(top + height + bottom, width, CV_8UC3, cv::Scalar(255, 255, 255));
  double y_max = 10;
  for (const auto& r : rows) {
    y_max = std::max(y_max, r.psnr_db);
  }
  y_max = std::ceil(y_max / 5.0) * 5.0 + 5.0;
  auto yOf = [&](double v) {
    return top + height - static_cast<int>(std::lround(v / y_max * height));
  };
  const auto font = cv::FONT_HERSHEY_SIMPLEX;
  // Axes and grid.
  for (double v = 0; v <= y_max + 1e-9; v += 5) {
    const int y = yOf(v);
    cv::line(img, {left, y}, {width - right, y}, cv::Scalar(225, 225, 225), 1);
    cv::putText(img, fmt::format("{:g}", v), {left - 40, y + 5}, font, 0.45, cv::Scalar(0, 0, 0), 1,
                cv::LINE_AA);
  }
  cv::line(img, {left, top}, {left, top + height}, cv::Scalar(0, 0, 0), 1);
  cv::putText(img, title, {left, 30}, font, 0.6, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  int g = 0;
  for (const auto& s : scenes) {
    for (double z : planes) {
      const int x0 = left + g * group_w + gap / 2;
      for (size_t m = 0; m < kMethods.size(); ++m) {
        const int x = x0 + static_cast<int>(m) * bar_w;
        if (const EvalRow* r = find(rows, s, z, kMethods[m])) {
          cv::rectangle(img, {x, yOf(r->psnr_db)}, {x + bar_w - 3, yOf(0)},
                        methodColor(kMethods[m]), cv::FILLED);
        }
        if (const auto paper = paperPsnr(s, z, kMethods[m])) {
          const int y = yOf(*paper);
          cv::line(img, {x - 2, y}, {x + bar_w - 1, y}, cv::Scalar(0, 0, 0), 2);
        }
      }
      cv::putText(img, fmt::format("{:g}mm", z), {x0, top + height + 20}, font, 0.42,
                  cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
      if (z == planes.front()) {
        cv::putText(img, s, {x0, top + height + 42}, font, 0.5, cv::Scalar(0, 0, 0), 1,
                    cv::LINE_AA);
      }
      ++g;
    }
  }
  // Legend.
  int lx = left;
  for (const auto& m : kMethods) {
    cv::rectangle(img, {lx, top + height + 65}, {lx + 18, top + height + 83}, methodColor(m),
                  cv::FILLED);
    cv::putText(img, m, {lx + 24, top + height + 80}, font, 0.5, cv::Scalar(0, 0, 0), 1,
                cv::LINE_AA);
    lx += 170;
  }
  return img;
}

cv::Mat contactSheet(const std::vector<std::vector<SheetTile>>& rows, int tile_px,
                     const std::string& title) {
  const int label_h = 28, title_h = 40, pad = 8;
  size_t cols = 0;
  for (const auto& r : rows) {
    cols = std::max(cols, r.size());
  }
  const int w = pad + static_cast<int>(cols) * (tile_px + pad);
  const int h = title_h + static_cast<int>(rows.size()) * (tile_px + label_h + pad);
  cv::Mat sheet(h, w, CV_8UC3, cv::Scalar(255, 255, 255));
  const auto font = cv::FONT_HERSHEY_SIMPLEX;
  cv::putText(sheet, title, {pad, 28}, font, 0.7, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  for (size_t r = 0; r < rows.size(); ++r) {
    for (size_t c = 0; c < rows[r].size(); ++c) {
      const SheetTile& tile = rows[r][c];
      const int x = pad + static_cast<int>(c) * (tile_px + pad);
      const int y = title_h + static_cast<int>(r) * (tile_px + label_h + pad);
      cv::putText(sheet, tile.label, {x, y + 20}, font, 0.55, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
      if (tile.image.empty()) {
        continue;
      }
      cv::Mat scaled;
      const double k = static_cast<double>(tile_px) / std::max(tile.image.cols, tile.image.rows);
      cv::resize(tile.image, scaled, cv::Size(), k, k, cv::INTER_AREA);
      scaled.copyTo(sheet(cv::Rect(x, y + label_h, scaled.cols, scaled.rows)));
    }
  }
  return sheet;
}

}  // namespace lenslet::tool
