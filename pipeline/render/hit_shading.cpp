#include "pipeline/render/hit_shading.h"

#include <algorithm>

namespace lenslet {

namespace {

// sampleBilinear (color_sampler.h) in float: the same area (half a pixel
// beyond the outermost centres, clamped) and the same weights. NaN fails the
// area test, so a hit whose triangle has a vertex without colour gets none.
inline bool sampleBilinearFast(const cv::Mat& image, float u, float v, cv::Vec3b& out) {
  const float max_u = static_cast<float>(image.cols) - 0.5f;
  const float max_v = static_cast<float>(image.rows) - 0.5f;
  if (!(u >= -0.5f && v >= -0.5f && u <= max_u && v <= max_v)) {
    return false;
  }
  const float uc = std::clamp(u, 0.0f, static_cast<float>(image.cols - 1));
  const float vc = std::clamp(v, 0.0f, static_cast<float>(image.rows - 1));
  const int u0 = std::min(static_cast<int>(uc), image.cols - 1);
  const int v0 = std::min(static_cast<int>(vc), image.rows - 1);
  const int u1 = std::min(u0 + 1, image.cols - 1);
  const int v1 = std::min(v0 + 1, image.rows - 1);
  const float fu = uc - static_cast<float>(u0);
  const float fv = vc - static_cast<float>(v0);
  const uint8_t* r0 = image.ptr<uint8_t>(v0);
  const uint8_t* r1 = image.ptr<uint8_t>(v1);
  const int a = 3 * u0, b = 3 * u1;
  for (int c = 0; c < 3; ++c) {
    const float top =
        static_cast<float>(r0[a + c]) + fu * static_cast<float>(int{r0[b + c]} - int{r0[a + c]});
    const float bottom =
        static_cast<float>(r1[a + c]) + fu * static_cast<float>(int{r1[b + c]} - int{r1[a + c]});
    out[c] = static_cast<uint8_t>(top + fv * (bottom - top) + 0.5f);
  }
  return true;
}

}  // namespace

void shadeLensHits(const DisplayGeometry& display, LensIndex lens,
                   const std::vector<PixelHit>& hits, const GridMesh& mesh,
                   const HitColorSource& color, const cv::Vec3b& background, cv::Mat& eia) {
  const PixelSpan cols = display.columnSpan(lens.i);
  const PixelSpan rows = display.rowSpan(lens.j);
  const int width = display.eiaWidth();
  const float* uv = color.vertex_uv.data();
  const uint32_t* triangles = mesh.triangles.data();
  for (int y = rows.begin; y < rows.end; ++y) {
    cv::Vec3b* dst = eia.ptr<cv::Vec3b>(y);
    const PixelHit* row = &hits[static_cast<size_t>(y) * width];
    for (int x = cols.begin; x < cols.end; ++x) {
      const PixelHit& h = row[x];
      dst[x] = background;
      if (h.prim == PixelHit::kNoHit) {
        continue;
      }
      const uint32_t* tri = &triangles[3 * static_cast<size_t>(h.prim)];
      const float* a = &uv[2 * static_cast<size_t>(tri[0])];
      const float* b = &uv[2 * static_cast<size_t>(tri[1])];
      const float* c = &uv[2 * static_cast<size_t>(tri[2])];
      const float w = 1.0f - h.u - h.v;
      const float u = a[0] * w + b[0] * h.u + c[0] * h.v;
      const float v = a[1] * w + b[1] * h.u + c[1] * h.v;
      sampleBilinearFast(color.image, u, v, dst[x]);
    }
  }
}

}  // namespace lenslet
