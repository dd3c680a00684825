#include "pipeline/render/lens_rays.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

namespace lenslet {

namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();
// Slack on [tnear, tfar] (mm) for float rounding: a short segment still lets
// Embree cull more nodes.
constexpr float kSlackMm = 1.0f;

// Where a ray o + s D (D = (sx, sy, 1) up to sign, s the distance along z)
// is inside the slab [lo, hi] of one axis: s in [enter, leave].
struct SlabSpan {
  float enter, leave;
};

SlabSpan slab(double o, double d, double lo, double hi) {
  if (std::abs(d) < 1e-12) {
    // Parallel to the slab: inside everywhere or nowhere.
    return o >= lo && o <= hi ? SlabSpan{-kInf, kInf} : SlabSpan{kInf, -kInf};
  }
  const double a = (lo - o) / d, b = (hi - o) / d;
  return {static_cast<float>(std::min(a, b)), static_cast<float>(std::max(a, b))};
}

// Whether any ray of the lens can reach the box: at height z its rays are
// within c + z (c - q) / g for its pixels q, so over the box's depth range
// they stay inside an interval per axis.
bool lensReaches(const DisplayGeometry& display, LensIndex lens, const Aabb& bounds) {
  const PixelSpan cols = display.columnSpan(lens.i);
  const PixelSpan rows = display.rowSpan(lens.j);
  const Vec3 c = display.lensCenter(lens);
  const double g = display.gap();
  const Vec3 q_first = display.pixelCenter({cols.begin, rows.begin});
  const Vec3 q_last = display.pixelCenter({cols.end - 1, rows.end - 1});
  auto reaches = [&](double centre, double q0, double q1, double lo, double hi) {
    const double a0 = (centre - q0) / g, a1 = (centre - q1) / g;
    const double e[4] = {bounds.lo.z * a0, bounds.lo.z * a1, bounds.hi.z * a0, bounds.hi.z * a1};
    constexpr double kLensSlackMm = 1.0;
    return centre + std::min({e[0], e[1], e[2], e[3]}) <= hi + kLensSlackMm &&
           centre + std::max({e[0], e[1], e[2], e[3]}) >= lo - kLensSlackMm;
  };
  return reaches(c.x, q_first.x, q_last.x, bounds.lo.x, bounds.hi.x) &&
         reaches(c.y, q_first.y, q_last.y, bounds.lo.y, bounds.hi.y);
}

// Per column (x) or row (y) of a lens: the slope, the origin and the slab
// span, all independent of the other axis.
struct AxisRays {
  std::vector<float> slope, origin, enter, leave;
  void resize(int n) {
    for (std::vector<float>* v : {&slope, &origin, &enter, &leave}) {
      v->resize(static_cast<size_t>(n));
    }
  }
};

}  // namespace

size_t makeLensRays(const DisplayGeometry& display, LensIndex lens, Pickup pickup,
                    const Aabb& bounds, LensRays& rays) {
  const PixelSpan cols = display.columnSpan(lens.i);
  const PixelSpan rows = display.rowSpan(lens.j);
  const Vec3 c = display.lensCenter(lens);
  const double g = display.gap();
  const double pitch = display.pixelPitch();
  rays.cx = c.x;
  rays.cy = c.y;
  rays.gap = g;
  rays.px_scale = 1.0 / pitch;
  rays.px_offset = display.pixelCoordX(0.0);
  rays.py_scale = -1.0 / pitch;
  rays.py_offset = display.pixelCoordY(0.0);
  rays.x0 = cols.begin;
  rays.y0 = rows.begin;
  rays.resize(cols.size(), rows.size());
  if (bounds.empty() || cols.size() <= 0 || rows.size() <= 0 ||
      !lensReaches(display, lens, bounds)) {
    return 0;
  }
  const bool orthoscopic = pickup == Pickup::Orthoscopic;
  // The ray of a pixel is o + s D with D = sign (sx, sy, 1): orthoscopic
  // rays start where z = front_z, in front of the model's front-most point,
  // and run back toward the lens (sign -1); direct ones leave the lens
  // centre toward +z.
  const double front_z = bounds.hi.z + 1.0;
  const double sign = orthoscopic ? -1.0 : 1.0;
  const double o_z = orthoscopic ? c.z + front_z : c.z;
  // Reused by each pool thread from lens to lens.
  thread_local AxisRays xs, ys;
  auto axis = [&](AxisRays& a, int begin, int count, double centre, double lo, double hi,
                  auto pixel_coord) {
    a.resize(count);
    for (int k = 0; k < count; ++k) {
      const double slope = (centre - pixel_coord(begin + k)) / g;
      const double origin = orthoscopic ? centre + front_z * slope : centre;
      const SlabSpan span = slab(origin, sign * slope, lo, hi);
      a.slope[static_cast<size_t>(k)] = static_cast<float>(slope);
      a.origin[static_cast<size_t>(k)] = static_cast<float>(origin);
      a.enter[static_cast<size_t>(k)] = span.enter;
      a.leave[static_cast<size_t>(k)] = span.leave;
    }
  };
  const double half_w = display.eiaWidth() * 0.5, half_h = display.eiaHeight() * 0.5;
  axis(xs, cols.begin, cols.size(), c.x, bounds.lo.x, bounds.hi.x,
       [&](int x) { return (x + 0.5 - half_w) * pitch; });
  axis(ys, rows.begin, rows.size(), c.y, bounds.lo.y, bounds.hi.y,
       [&](int y) { return (half_h - y - 0.5) * pitch; });
  const SlabSpan z_span = slab(o_z, sign, bounds.lo.z, bounds.hi.z);
  // Distances along the ray start at the origin (s >= 0).
  const float z_enter = std::max(0.0f, z_span.enter), z_leave = z_span.leave;

  const int width = cols.size();
  const float fsign = static_cast<float>(sign);
  const float org_z = static_cast<float>(o_z);
  const float* __restrict col_slope = xs.slope.data();
  const float* __restrict col_origin = xs.origin.data();
  const float* __restrict col_enter = xs.enter.data();
  const float* __restrict col_leave = xs.leave.data();
  size_t active = 0;
  for (int y = 0; y < rows.size(); ++y) {
    const size_t row = static_cast<size_t>(y) * static_cast<size_t>(width);
    const float sy = ys.slope[static_cast<size_t>(y)];
    const float org_y = ys.origin[static_cast<size_t>(y)];
    const float row_enter = std::max(z_enter, ys.enter[static_cast<size_t>(y)]);
    const float row_leave = std::min(z_leave, ys.leave[static_cast<size_t>(y)]);
    int32_t* __restrict valid = rays.valid.data() + row;
    float* __restrict ox = rays.org_x.data() + row;
    float* __restrict oy = rays.org_y.data() + row;
    float* __restrict oz = rays.org_z.data() + row;
    float* __restrict dx = rays.dir_x.data() + row;
    float* __restrict dy = rays.dir_y.data() + row;
    float* __restrict dz = rays.dir_z.data() + row;
    float* __restrict tnear = rays.tnear.data() + row;
    float* __restrict tfar = rays.tfar.data() + row;
    const float sy2_1 = sy * sy + 1.0f;
    int row_active = 0;
    // Vectorised (no branches): one square root and division per pixel.
    for (int x = 0; x < width; ++x) {
      const float sx = col_slope[x];
      const float n = std::sqrt(sx * sx + sy2_1);  // |(sx, sy, 1)|: t = n s
      const float inv = fsign / n;
      const float enter = std::max(row_enter, col_enter[x]);
      const float leave = std::min(row_leave, col_leave[x]);
      const bool in = enter <= leave;
      valid[x] = in ? -1 : 0;
      row_active += in ? 1 : 0;
      ox[x] = col_origin[x];
      oy[x] = org_y;
      oz[x] = org_z;
      dx[x] = sx * inv;
      dy[x] = sy * inv;
      dz[x] = inv;
      tnear[x] = std::max(0.0f, n * enter - kSlackMm);
      tfar[x] = n * leave + kSlackMm;
    }
    active += static_cast<size_t>(row_active);
  }
  return active;
}

}  // namespace lenslet
