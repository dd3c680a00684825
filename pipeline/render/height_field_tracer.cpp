#include "pipeline/render/height_field_tracer.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <string>

// x86-64: the loops are compiled twice, for baseline x86-64 (SSE2) and for
// AVX2, and the constructor picks one from the CPU's features. Not FMA: a
// contracted a * b - c * d is no longer the exact negation of c * d - a * b,
// which the watertight edge test relies on (and the two builds would differ).
#if defined(__x86_64__) && defined(__GNUC__)
#define LENSLET_TRACER_HAS_AVX2 1
#define LENSLET_TARGET_AVX2 __attribute__((target("avx2")))
#else
#define LENSLET_TRACER_HAS_AVX2 0
#endif

namespace lenslet {

namespace {

constexpr int kPacket = 16;
// intersect() traces a packet of 16 as four of 4 (one row of the 4 x 4
// tile each): measured faster than 8 or 16 lanes at once, whose wider
// footprint makes every lane test more boxes and triangles.
constexpr int kLanesPerTrace = 4;
constexpr float kInf = std::numeric_limits<float>::infinity();
using Box = HeightFieldTracer::Box;
using Level = HeightFieldTracer::Level;

// Boxes grow by this much (mm, plus a relative part) so that float rounding
// in the slab test cannot cull a ray that hits a triangle on a box face.
constexpr float kPadAbs = 1e-3f;
constexpr float kPadRel = 1e-6f;

inline float fmin(float a, float b) {
  return a < b ? a : b;
}
inline float fmax(float a, float b) {
  return a > b ? a : b;
}

template <int kLanes>
struct Lanes {
  alignas(64) float ox[kLanes], oy[kLanes], oz[kLanes];
  alignas(64) float dx[kLanes], dy[kLanes], dz[kLanes];
  alignas(64) float ix[kLanes], iy[kLanes], iz[kLanes];  // 1 / d, never infinite
  alignas(64) float tnear[kLanes];
  alignas(64) float tfar[kLanes];  // the ray's tfar, then the closest hit so far
  alignas(64) int32_t live[kLanes];
  // Best hit so far.
  alignas(64) float u[kLanes], v[kLanes];
  alignas(64) uint32_t prim[kLanes];
  alignas(64) int32_t hit[kLanes];
};

inline float safeInverse(float d) {
  // A zero component would give 0 * inf in the slab test; a tiny one keeps
  // the test conservative (the ray is taken as very slightly tilted).
  constexpr float kTiny = 1e-20f;
  return 1.0f / (std::abs(d) < kTiny ? (d < 0.0f ? -kTiny : kTiny) : d);
}

// Per-lane entry distance of the rays into `b` (+inf for lanes that miss it
// within [tnear, tfar]); returns the smallest over the lanes.
template <int kLanes>
[[gnu::always_inline]] inline float slab(const Lanes<kLanes>& r, const Box& b, float* entry) {
  float best = kInf;
  for (int k = 0; k < kLanes; ++k) {
    const float x0 = (b.lo[0] - r.ox[k]) * r.ix[k], x1 = (b.hi[0] - r.ox[k]) * r.ix[k];
    const float y0 = (b.lo[1] - r.oy[k]) * r.iy[k], y1 = (b.hi[1] - r.oy[k]) * r.iy[k];
    const float z0 = (b.lo[2] - r.oz[k]) * r.iz[k], z1 = (b.hi[2] - r.oz[k]) * r.iz[k];
    const float tmin = fmax(fmax(fmin(x0, x1), fmin(y0, y1)), fmax(fmin(z0, z1), r.tnear[k]));
    const float tmax = fmin(fmin(fmax(x0, x1), fmax(y0, y1)), fmin(fmax(z0, z1), r.tfar[k]));
    const bool in = r.live[k] != 0 && tmin <= tmax;
    entry[k] = in ? tmin : kInf;
    best = fmin(best, entry[k]);
  }
  return best;
}

// Closest hits of the lanes with triangle (p0, p1, p2), grid index `prim`.
// Edge functions: w0 = d . (B x C), w1 = d . (C x A), w2 = d . (A x B) with
// A, B, C the vertices relative to the ray origin; a hit has all three of
// one sign. A shared edge gives its two triangles exactly opposite values.
template <int kLanes>
[[gnu::always_inline]] inline void triangle(Lanes<kLanes>& r, const float* p0, const float* p1,
                                            const float* p2, uint32_t prim) {
  for (int k = 0; k < kLanes; ++k) {
    const float ax = p0[0] - r.ox[k], ay = p0[1] - r.oy[k], az = p0[2] - r.oz[k];
    const float bx = p1[0] - r.ox[k], by = p1[1] - r.oy[k], bz = p1[2] - r.oz[k];
    const float cx = p2[0] - r.ox[k], cy = p2[1] - r.oy[k], cz = p2[2] - r.oz[k];
    const float bcx = by * cz - bz * cy, bcy = bz * cx - bx * cz, bcz = bx * cy - by * cx;
    const float cax = cy * az - cz * ay, cay = cz * ax - cx * az, caz = cx * ay - cy * ax;
    const float abx = ay * bz - az * by, aby = az * bx - ax * bz, abz = ax * by - ay * bx;
    const float w0 = r.dx[k] * bcx + r.dy[k] * bcy + r.dz[k] * bcz;
    const float w1 = r.dx[k] * cax + r.dy[k] * cay + r.dz[k] * caz;
    const float w2 = r.dx[k] * abx + r.dy[k] * aby + r.dz[k] * abz;
    const float den = w0 + w1 + w2;
    const bool pos = w0 >= 0.0f && w1 >= 0.0f && w2 >= 0.0f;
    const bool neg = w0 <= 0.0f && w1 <= 0.0f && w2 <= 0.0f;
    const float inv = 1.0f / (den != 0.0f ? den : 1.0f);
    // The distance from the plane through the edges (small vectors): the
    // triple products above lose most of their digits on a triangle seen
    // almost edge-on, enough to pick the farther of two folded triangles.
    const float e1x = bx - ax, e1y = by - ay, e1z = bz - az;
    const float e2x = cx - ax, e2y = cy - ay, e2z = cz - az;
    const float nx = e1y * e2z - e1z * e2y, ny = e1z * e2x - e1x * e2z, nz = e1x * e2y - e1y * e2x;
    const float nd = r.dx[k] * nx + r.dy[k] * ny + r.dz[k] * nz;
    const float t = (ax * nx + ay * ny + az * nz) / (nd != 0.0f ? nd : 1.0f);
    const bool take = r.live[k] != 0 && (pos || neg) && den != 0.0f && nd != 0.0f &&
                      t >= r.tnear[k] && t < r.tfar[k];
    r.tfar[k] = take ? t : r.tfar[k];
    r.u[k] = take ? w1 * inv : r.u[k];
    r.v[k] = take ? w2 * inv : r.v[k];
    r.prim[k] = take ? prim : r.prim[k];
    r.hit[k] = take ? -1 : r.hit[k];
  }
}

template <int kLanes>
[[gnu::always_inline]] inline float largestFar(const Lanes<kLanes>& r) {
  float m = -kInf;
  for (int k = 0; k < kLanes; ++k) {
    m = fmax(m, r.live[k] != 0 ? r.tfar[k] : -kInf);
  }
  return m;
}

struct Candidate {
  float entry;
  int x, y;
};

// Sorts up to four candidates by entry distance, nearest first.
inline void sortCandidates(Candidate* c, int n) {
  for (int i = 1; i < n; ++i) {
    const Candidate key = c[i];
    int j = i - 1;
    while (j >= 0 && c[j].entry > key.entry) {
      c[j + 1] = c[j];
      --j;
    }
    c[j + 1] = key;
  }
}

template <int kLanes>
[[gnu::always_inline]] inline void traceLanes(const std::vector<Level>& levels,
                                              const GridMesh& mesh, const RayPacket16& rays,
                                              HitPacket16& hits, int first) {
  Lanes<kLanes> r;
  bool any = false;
  for (int k = 0; k < kLanes; ++k) {
    const bool live = rays.valid[first + k] != 0;
    any = any || live;
    r.live[k] = live ? -1 : 0;
    r.ox[k] = live ? rays.org_x[first + k] : 0.0f;
    r.oy[k] = live ? rays.org_y[first + k] : 0.0f;
    r.oz[k] = live ? rays.org_z[first + k] : 0.0f;
    r.dx[k] = live ? rays.dir_x[first + k] : 0.0f;
    r.dy[k] = live ? rays.dir_y[first + k] : 0.0f;
    r.dz[k] = live ? rays.dir_z[first + k] : 1.0f;
    r.tnear[k] = live ? rays.tnear[first + k] : 1.0f;
    r.tfar[k] = live ? rays.tfar[first + k] : 0.0f;
    r.ix[k] = safeInverse(r.dx[k]);
    r.iy[k] = safeInverse(r.dy[k]);
    r.iz[k] = safeInverse(r.dz[k]);
    r.u[k] = r.v[k] = 0.0f;
    r.prim[k] = 0;
    r.hit[k] = 0;
  }
  if (any) {
    const int top = static_cast<int>(levels.size()) - 1;
    const float* pos = mesh.positions.data();
    const uint8_t* kept = mesh.triangle_kept.data();
    const int w = mesh.width;
    const int cells_x = levels[0].width;
    struct Entry {
      float entry;
      int level, x, y;
    };
    Entry stack[4 * 32];
    int sp = 0;
    alignas(64) float entry[kLanes];
    if (slab(r, levels[static_cast<size_t>(top)].boxes[0], entry) < kInf) {
      stack[sp++] = {-kInf, top, 0, 0};
    }
    float far = largestFar(r);
    while (sp > 0) {
      const Entry e = stack[--sp];
      if (e.entry > far) {
        continue;
      }
      if (e.level == 0) {
        const int cell = e.y * cells_x + e.x;
        const uint32_t t0 = 2u * static_cast<uint32_t>(cell);
        const int v1 = e.y * w + e.x;
        const float* p1 = pos + 3 * v1;
        const float* p2 = p1 + 3;
        const float* p4 = p1 + 3 * w;
        const float* p3 = p4 + 3;
        if (kept[t0] != 0) {
          triangle(r, p1, p2, p4, t0);
        }
        if (kept[t0 + 1] != 0) {
          triangle(r, p2, p3, p4, t0 + 1);
        }
        far = largestFar(r);
        continue;
      }
      const Level& child = levels[static_cast<size_t>(e.level - 1)];
      Candidate c[4];
      int n = 0;
      const int x_end = std::min(2 * e.x + 2, child.width);
      const int y_end = std::min(2 * e.y + 2, child.height);
      for (int y = 2 * e.y; y < y_end; ++y) {
        for (int x = 2 * e.x; x < x_end; ++x) {
          const float t = slab(r, child.boxes[static_cast<size_t>(y * child.width + x)], entry);
          if (t < kInf) {
            c[n++] = {t, x, y};
          }
        }
      }
      sortCandidates(c, n);
      for (int i = n - 1; i >= 0; --i) {
        stack[sp++] = {c[i].entry, e.level - 1, c[i].x, c[i].y};
      }
    }
  }
  for (int k = 0; k < kLanes; ++k) {
    const bool hit = r.hit[k] != 0;
    hits.t[first + k] = hit ? r.tfar[k] : kInf;
    hits.prim[first + k] = hit ? r.prim[k] : 0;
    hits.u[first + k] = hit ? r.u[k] : 0.0f;
    hits.v[first + k] = hit ? r.v[k] : 0.0f;
  }
}

template <int kLanes>
[[gnu::always_inline]] inline void traceLoops(const std::vector<Level>& levels,
                                              const GridMesh& mesh, const RayPacket16& rays,
                                              HitPacket16& hits) {
  for (int first = 0; first < kPacket; first += kLanes) {
    traceLanes<kLanes>(levels, mesh, rays, hits, first);
  }
}

Box emptyBox() {
  // +inf on both sides: every slab test misses it, whatever the ray's signs.
  return Box{{kInf, kInf, kInf}, {kInf, kInf, kInf}};
}

bool isEmpty(const Box& b) {
  return b.lo[0] == kInf;
}

void extend(Box& b, const float* p) {
  for (int a = 0; a < 3; ++a) {
    b.lo[a] = std::min(b.lo[a], p[a]);
    b.hi[a] = std::max(b.hi[a], p[a]);
  }
}

// One ray of a lens.
struct Ray1 {
  float ox, oy, oz, dx, dy, dz, tnear;
};

// triangle() for one ray, with the same arithmetic in the same order (so the
// same bits): closest hit below `best` updates best, u, v.
[[gnu::always_inline]] inline bool triangle1(const Ray1& r, const float* p0, const float* p1,
                                             const float* p2, float& best, float& u, float& v) {
  const float ax = p0[0] - r.ox, ay = p0[1] - r.oy, az = p0[2] - r.oz;
  const float bx = p1[0] - r.ox, by = p1[1] - r.oy, bz = p1[2] - r.oz;
  const float cx = p2[0] - r.ox, cy = p2[1] - r.oy, cz = p2[2] - r.oz;
  const float bcx = by * cz - bz * cy, bcy = bz * cx - bx * cz, bcz = bx * cy - by * cx;
  const float cax = cy * az - cz * ay, cay = cz * ax - cx * az, caz = cx * ay - cy * ax;
  const float abx = ay * bz - az * by, aby = az * bx - ax * bz, abz = ax * by - ay * bx;
  const float w0 = r.dx * bcx + r.dy * bcy + r.dz * bcz;
  const float w1 = r.dx * cax + r.dy * cay + r.dz * caz;
  const float w2 = r.dx * abx + r.dy * aby + r.dz * abz;
  const float den = w0 + w1 + w2;
  const bool pos = w0 >= 0.0f && w1 >= 0.0f && w2 >= 0.0f;
  const bool neg = w0 <= 0.0f && w1 <= 0.0f && w2 <= 0.0f;
  // Most rays tested here miss: the distance only for the others.
  if (!(pos || neg) || den == 0.0f) {
    return false;
  }
  const float e1x = bx - ax, e1y = by - ay, e1z = bz - az;
  const float e2x = cx - ax, e2y = cy - ay, e2z = cz - az;
  const float nx = e1y * e2z - e1z * e2y, ny = e1z * e2x - e1x * e2z, nz = e1x * e2y - e1y * e2x;
  const float nd = r.dx * nx + r.dy * ny + r.dz * nz;
  const float t = (ax * nx + ay * ny + az * nz) / (nd != 0.0f ? nd : 1.0f);
  if (nd != 0.0f && t >= r.tnear && t < best) {
    const float inv = 1.0f / den;
    best = t;
    u = w1 * inv;
    v = w2 * inv;
    return true;
  }
  return false;
}

// Nearer than this to the lens plane (mm), a point's projection through the
// lens centre is taken as unbounded (the whole lens may see it).
constexpr float kMinProjectedZ = 0.5f;
// Pixels (EIA pixel units) added around a projected triangle or box: ten
// times the float rounding of rays, projections and the 3D test (about
// 1e-3 px at worst, for points half a millimetre from the lens plane; 1e-4 px
// at the model's usual depths). Each pixel within the margin costs a 3D test:
// at 0.05 px, two thirds of those tests missed.
constexpr float kRectMargin = 0.01f;

// The pyramid is walked down to blocks of 2^kBlockLevel x 2^kBlockLevel
// cells (eight lanes wide), whose cells are then bounded eight at a time.
constexpr int kBlockLevel = 3;

struct PixelRect {
  int x0, y0, x1, y1;  // inclusive
  bool empty() const { return x0 > x1 || y0 > y1; }
};

inline int floorToInt(float v) {
  return static_cast<int>(std::floor(std::clamp(v, -1e7f, 1e7f)));
}
inline int ceilToInt(float v) {
  return static_cast<int>(std::ceil(std::clamp(v, -1e7f, 1e7f)));
}

inline PixelRect clipRect(float px_lo, float px_hi, float py_lo, float py_hi, const PixelRect& to) {
  return PixelRect{std::max(to.x0, ceilToInt(px_lo - kRectMargin)),
                   std::max(to.y0, ceilToInt(py_lo - kRectMargin)),
                   std::min(to.x1, floorToInt(px_hi + kRectMargin)),
                   std::min(to.y1, floorToInt(py_hi + kRectMargin))};
}

// Eight floats or ints: AVX2 registers in the AVX2 build, pairs of SSE2
// registers in the baseline one (same operations, so the same bits). The
// helpers are always inlined, so no vector crosses a call and the ABI note
// that GCC gives for 32-byte vectors without AVX does not apply.
#pragma GCC diagnostic ignored "-Wpsabi"
using F8 = float __attribute__((vector_size(32)));
using I8 = int32_t __attribute__((vector_size(32)));

[[gnu::always_inline]] inline F8 load8(const float* p) {
  F8 v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
[[gnu::always_inline]] inline F8 splat(float v) {
  return F8{} + v;
}
[[gnu::always_inline]] inline F8 vmin(F8 a, F8 b) {
  return a < b ? a : b;
}
[[gnu::always_inline]] inline F8 vmax(F8 a, F8 b) {
  return a > b ? a : b;
}
[[gnu::always_inline]] inline I8 vmin(I8 a, I8 b) {
  return a < b ? a : b;
}
[[gnu::always_inline]] inline I8 vmax(I8 a, I8 b) {
  return a > b ? a : b;
}
// floor and ceil to int of values within +-1e7 (clamped), by truncation.
[[gnu::always_inline]] inline F8 clampRange(F8 v) {
  return vmax(vmin(v, splat(1e7f)), splat(-1e7f));
}
[[gnu::always_inline]] inline I8 floorI(F8 v) {
  v = clampRange(v);
  const I8 t = __builtin_convertvector(v, I8);
  return t + (v < __builtin_convertvector(t, F8));  // true is -1
}
[[gnu::always_inline]] inline I8 ceilI(F8 v) {
  v = clampRange(v);
  const I8 t = __builtin_convertvector(v, I8);
  return t - (v > __builtin_convertvector(t, F8));
}
// Bit k set where lane k of the mask is true (-1): lane weights summed by
// halving shuffles (no ISA-specific builtin, so both builds share it).
[[gnu::always_inline]] inline unsigned bits8(I8 m) {
  I8 v = m & I8{1, 2, 4, 8, 16, 32, 64, 128};
  v |= __builtin_shufflevector(v, v, 4, 5, 6, 7, 0, 1, 2, 3);
  v |= __builtin_shufflevector(v, v, 2, 3, 0, 1, 6, 7, 4, 5);
  v |= __builtin_shufflevector(v, v, 1, 0, 3, 2, 5, 4, 7, 6);
  return static_cast<unsigned>(v[0]);
}

// Whether pixel (px, py) passes testPixels' 2D prefilter for the projected
// triangle (a, b, c), per lane: within kRectMargin of it, or a triangle too
// thin for the prefilter. The same operations in the same order as there.
[[gnu::always_inline]] inline I8 insideEdges(F8 ax, F8 ay, F8 bx, F8 by, F8 cx, F8 cy, I8 px,
                                             I8 py) {
  const F8 area = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax);
  const I8 thin = ~(vmax(area, -area) > 1e-3f);
  const F8 s = area > 0.0f ? splat(1.0f) : splat(-1.0f);
  const F8 fx = __builtin_convertvector(px, F8), fy = __builtin_convertvector(py, F8);
  const F8 vx[3] = {ax, bx, cx}, vy[3] = {ay, by, cy};
  I8 in = ~I8{};
  for (int i = 0; i < 3; ++i) {
    const F8 dx = vx[(i + 1) % 3] - vx[i], dy = vy[(i + 1) % 3] - vy[i];
    const F8 ea = -s * dy, eb = s * dx;
    const F8 ec = s * (dy * vx[i] - dx * vy[i]) + kRectMargin * (vmax(dx, -dx) + vmax(dy, -dy));
    in &= ea * fx + eb * fy + ec >= 0.0f;
  }
  return thin | in;
}

// A row of up to 9 vertices projected through the lens centre, as two
// overlapping vectors: lane i holds vertex i (suffix 0) and vertex i + 1
// (suffix 1) of the row.
struct VertexRow {
  F8 qx0, qy0, qx1, qy1;
  I8 bad0, bad1;  // too near the lens plane for a bounded projection
  I8 pos0, pos1;  // in front of the lens plane
};

[[gnu::always_inline]] inline void rasterLens(const std::vector<Level>& levels,
                                              const GridMesh& mesh, const float* planes,
                                              size_t plane_stride, const uint8_t* kept_bits,
                                              int kept_groups, const LensRays& rays,
                                              LensHits& hits) {
  const int lw = rays.width, lh = rays.height;
  const size_t n = static_cast<size_t>(lw) * static_cast<size_t>(lh);
  // The rectangle of pixels that have a ray at all (lens-local).
  PixelRect live{lw, lh, -1, -1};
  for (int y = 0; y < lh; ++y) {
    for (int x = 0; x < lw; ++x) {
      if (rays.valid[static_cast<size_t>(y) * lw + x] != 0) {
        live.x0 = std::min(live.x0, x);
        live.x1 = std::max(live.x1, x);
        live.y0 = std::min(live.y0, y);
        live.y1 = std::max(live.y1, y);
      }
    }
  }
  if (live.empty()) {
    hits.resize(n);
    return;
  }
  // Every entry is written below (the last loop fills the pixels not hit).
  hits.t.resize(n);
  hits.prim.resize(n);
  hits.u.resize(n);
  hits.v.resize(n);
  // hits.t holds the ray's tfar until it is hit, then the closest hit.
  thread_local std::vector<uint8_t> hit;
  hit.assign(n, 0);
  for (size_t i = 0; i < n; ++i) {
    hits.t[i] = rays.valid[i] != 0 ? rays.tfar[i] : -kInf;
  }
  // Pixel coordinates of the projection of (x, y, z) through the lens centre:
  // px = ax + bx (cx - x) / z, py = ay + by (cy - y) / z.
  const float cx = static_cast<float>(rays.cx), cy = static_cast<float>(rays.cy);
  // Lens-local pixel coordinates (0 at the lens's first pixel), so that the
  // edge functions below stay small numbers.
  const float ax = static_cast<float>(rays.px_scale * rays.cx + rays.px_offset - rays.x0);
  const float bx = static_cast<float>(rays.px_scale * rays.gap);
  const float ay = static_cast<float>(rays.py_scale * rays.cy + rays.py_offset - rays.y0);
  const float by = static_cast<float>(rays.py_scale * rays.gap);

  const float* pos = mesh.positions.data();
  const uint8_t* kept = mesh.triangle_kept.data();
  const int w = mesh.width;
  const int cells_x = levels[0].width;
  const int cells_y = levels[0].height;
  struct Entry {
    int level, x, y;
  };
  Entry stack[4 * 32];
  int sp = 0;
  stack[sp++] = {static_cast<int>(levels.size()) - 1, 0, 0};

  // The lens's rays have slopes |dx / dz| <= slope_x, |dy / dz| <= slope_y,
  // so at height z they are within |z| slope of the lens centre: a box
  // laterally `d` away from it is reached only where |z| >= d / slope.
  const double qx_first = (rays.x0 - rays.px_offset) / rays.px_scale;
  const double qx_last = (rays.x0 + lw - 1 - rays.px_offset) / rays.px_scale;
  const double qy_first = (rays.y0 - rays.py_offset) / rays.py_scale;
  const double qy_last = (rays.y0 + lh - 1 - rays.py_offset) / rays.py_scale;
  const float slope_x = static_cast<float>(
      1.001 * std::max(std::abs(rays.cx - qx_first), std::abs(rays.cx - qx_last)) / rays.gap +
      1e-6);
  const float slope_y = static_cast<float>(
      1.001 * std::max(std::abs(rays.cy - qy_first), std::abs(rays.cy - qy_last)) / rays.gap +
      1e-6);
  // Pixels whose rays may pass through the box [lo, hi]: the bounding
  // rectangle of its projection through the lens centre, taken over the
  // parts of it the rays can reach on either side of the lens plane.
  auto boxRect = [&](const float* lo, const float* hi) __attribute__((always_inline)) {
    const float dx = std::max({0.0f, lo[0] - cx, cx - hi[0]});
    const float dy = std::max({0.0f, lo[1] - cy, cy - hi[1]});
    const float reach_any = std::max(dx / slope_x, dy / slope_y);
    const float reach = std::max(kMinProjectedZ, reach_any);
    PixelRect out{live.x1 + 1, live.y1 + 1, live.x0 - 1, live.y0 - 1};  // empty
    const float dx0 = bx * (cx - lo[0]), dx1 = bx * (cx - hi[0]);
    const float dy0 = by * (cy - lo[1]), dy1 = by * (cy - hi[1]);
    auto add = [&](float za, float zb) __attribute__((always_inline)) {
      const float i0 = 1.0f / za, i1 = 1.0f / zb;
      const float qx[4] = {dx0 * i0, dx0 * i1, dx1 * i0, dx1 * i1};
      const float qy[4] = {dy0 * i0, dy0 * i1, dy1 * i0, dy1 * i1};
      const PixelRect r = clipRect(ax + std::min({qx[0], qx[1], qx[2], qx[3]}),
                                   ax + std::max({qx[0], qx[1], qx[2], qx[3]}),
                                   ay + std::min({qy[0], qy[1], qy[2], qy[3]}),
                                   ay + std::max({qy[0], qy[1], qy[2], qy[3]}), live);
      if (!r.empty()) {
        out = out.empty() ? r
                          : PixelRect{std::min(out.x0, r.x0), std::min(out.y0, r.y0),
                                      std::max(out.x1, r.x1), std::max(out.y1, r.y1)};
      }
    };
    // Where the rays reach the box within kMinProjectedZ of the lens plane
    // (not only above the lens centre: a box beside it is reached from
    // |z| = reach_any on), its projection is taken as unbounded.
    if (reach_any < kMinProjectedZ && ((hi[2] >= reach_any && lo[2] < kMinProjectedZ) ||
                                       (lo[2] <= -reach_any && hi[2] > -kMinProjectedZ))) {
      return live;
    }
    if (hi[2] >= reach) {
      add(std::max(lo[2], reach), hi[2]);
    }
    if (lo[2] <= -reach) {
      add(lo[2], std::min(hi[2], -reach));
    }
    return out;
  };

  // Tests the pixels of `r` that lie inside the projected triangle (qa, qb,
  // qc) or within kRectMargin of it: the 2D edge functions only skip pixels
  // whose ray cannot hit it; the 3D test decides.
  auto testPixels = [&](const PixelRect& r, bool bounded, const float* q, const int* corner,
                        const float* p0, const float* p1, const float* p2, uint32_t prim)
      __attribute__((always_inline)) {
    const float qax = q[2 * corner[0]], qay = q[2 * corner[0] + 1];
    const float qbx = q[2 * corner[1]], qby = q[2 * corner[1] + 1];
    const float qcx = q[2 * corner[2]], qcy = q[2 * corner[2] + 1];
    const float area = (qbx - qax) * (qcy - qay) - (qby - qay) * (qcx - qax);
    // Edge i from vertex i to vertex i + 1: inside where A px + B py + C >= 0.
    float ea[3] = {0, 0, 0}, eb[3] = {0, 0, 0}, ec[3] = {1, 1, 1};
    if (bounded && std::abs(area) > 1e-3f) {
      const float s = area > 0.0f ? 1.0f : -1.0f;
      const float vx[3] = {qax, qbx, qcx}, vy[3] = {qay, qby, qcy};
      for (int i = 0; i < 3; ++i) {
        const float dx = vx[(i + 1) % 3] - vx[i], dy = vy[(i + 1) % 3] - vy[i];
        ea[i] = -s * dy;
        eb[i] = s * dx;
        ec[i] = s * (dy * vx[i] - dx * vy[i]) + kRectMargin * (std::abs(dx) + std::abs(dy));
      }
    }
    for (int py = r.y0; py <= r.y1; ++py) {
      const size_t row = static_cast<size_t>(py) * lw;
      const float fy = static_cast<float>(py);
      for (int px = r.x0; px <= r.x1; ++px) {
        const float fx = static_cast<float>(px);
        const size_t i = row + static_cast<size_t>(px);
        // One branch: the three edge tests are cheaper than mispredictions.
        const bool inside = (rays.valid[i] != 0) & (ea[0] * fx + eb[0] * fy + ec[0] >= 0.0f) &
                            (ea[1] * fx + eb[1] * fy + ec[1] >= 0.0f) &
                            (ea[2] * fx + eb[2] * fy + ec[2] >= 0.0f);
        if (!inside) {
          continue;
        }
        const Ray1 ray{rays.org_x[i], rays.org_y[i], rays.org_z[i], rays.dir_x[i],
                       rays.dir_y[i], rays.dir_z[i], rays.tnear[i]};
        if (triangle1(ray, p0, p1, p2, hits.t[i], hits.u[i], hits.v[i])) {
          hits.prim[i] = prim;
          hit[i] = 1;
        }
      }
    }
  };

  // The cell (x, y)'s triangles when its projection is unbounded (a corner
  // near the lens plane, or corners on both sides of it): each kept
  // triangle's pixels come from its box.
  auto unboundedCell = [&](int x, int y) {
    const uint32_t t0 = 2u * static_cast<uint32_t>(y * cells_x + x);
    const float* p1 = pos + 3 * (y * w + x);
    const float* p2 = p1 + 3;
    const float* p4 = p1 + 3 * w;
    const float* p3 = p4 + 3;
    auto triangleBoxRect = [&](const float* a, const float* b, const float* c) {
      const float lo[3] = {std::min({a[0], b[0], c[0]}), std::min({a[1], b[1], c[1]}),
                           std::min({a[2], b[2], c[2]})};
      const float hi[3] = {std::max({a[0], b[0], c[0]}), std::max({a[1], b[1], c[1]}),
                           std::max({a[2], b[2], c[2]})};
      return boxRect(lo, hi);
    };
    static constexpr float kNoQ[8] = {};
    static constexpr int kCorners[3] = {0, 1, 2};
    if (kept[t0] != 0) {  // (V1, V2, V4)
      const PixelRect r = triangleBoxRect(p1, p2, p4);
      if (!r.empty()) {
        testPixels(r, false, kNoQ, kCorners, p1, p2, p4, t0);
      }
    }
    if (kept[t0 + 1] != 0) {  // (V2, V3, V4)
      const PixelRect r = triangleBoxRect(p2, p3, p4);
      if (!r.empty()) {
        testPixels(r, false, kNoQ, kCorners, p2, p3, p4, t0 + 1);
      }
    }
  };

  // A block of up to 8 x 8 cells from (x0, y0): each row of cells at once,
  // eight lanes: project the vertices, bound each triangle's projection,
  // and test pixels only for the kept triangles whose rectangle holds one.
  const float* plane_iz = planes;
  const float* plane_xz = planes + plane_stride;
  const float* plane_yz = planes + 2 * plane_stride;
  const float* plane_z = planes + 3 * plane_stride;
  const F8 ax8 = splat(ax), bx8 = splat(bx), ay8 = splat(ay), by8 = splat(by);
  const F8 cx8 = splat(cx), cy8 = splat(cy);
  const F8 margin = splat(kRectMargin);
  const I8 live_x0 = I8{} + live.x0, live_x1 = I8{} + live.x1;
  const I8 live_y0 = I8{} + live.y0, live_y1 = I8{} + live.y1;
  auto projectRow = [&](int vy, int vx, VertexRow& r) __attribute__((always_inline)) {
    const size_t v = static_cast<size_t>(vy) * w + vx;
    for (int off = 0; off < 2; ++off) {
      const F8 iz = load8(plane_iz + v + off), xz = load8(plane_xz + v + off);
      const F8 yz = load8(plane_yz + v + off), z = load8(plane_z + v + off);
      const F8 qx = ax8 + bx8 * (cx8 * iz - xz);
      const F8 qy = ay8 + by8 * (cy8 * iz - yz);
      const I8 bad = ~((z > kMinProjectedZ) | (z < -kMinProjectedZ));
      const I8 front = z > 0.0f;
      (off == 0 ? r.qx0 : r.qx1) = qx;
      (off == 0 ? r.qy0 : r.qy1) = qy;
      (off == 0 ? r.bad0 : r.bad1) = bad;
      (off == 0 ? r.pos0 : r.pos1) = front;
    }
  };
  auto block = [&](int x0, int y0, int nx, int ny) __attribute__((always_inline)) {
    VertexRow a, b;
    projectRow(y0, x0, a);
    const unsigned lanes = (1u << nx) - 1u;
    for (int j = 0; j < ny; ++j) {
      const int y = y0 + j;
      projectRow(y + 1, x0, b);
      // Corners V1 = a0, V2 = a1, V3 = b1, V4 = b0.
      const I8 all_front = a.pos0 & a.pos1 & b.pos0 & b.pos1;
      const I8 any_front = a.pos0 | a.pos1 | b.pos0 | b.pos1;
      const I8 bounded = ~(a.bad0 | a.bad1 | b.bad0 | b.bad1) & (all_front | ~any_front);
      // Triangle 0 (V1, V2, V4) and 1 (V2, V3, V4).
      const F8 t0x_lo = vmin(vmin(a.qx0, a.qx1), b.qx0), t0x_hi = vmax(vmax(a.qx0, a.qx1), b.qx0);
      const F8 t0y_lo = vmin(vmin(a.qy0, a.qy1), b.qy0), t0y_hi = vmax(vmax(a.qy0, a.qy1), b.qy0);
      const F8 t1x_lo = vmin(vmin(a.qx1, b.qx1), b.qx0), t1x_hi = vmax(vmax(a.qx1, b.qx1), b.qx0);
      const F8 t1y_lo = vmin(vmin(a.qy1, b.qy1), b.qy0), t1y_hi = vmax(vmax(a.qy1, b.qy1), b.qy0);
      alignas(32) int32_t rect[2][4][8];
      const I8 r0x0 = vmax(ceilI(t0x_lo - margin), live_x0);
      const I8 r0x1 = vmin(floorI(t0x_hi + margin), live_x1);
      const I8 r0y0 = vmax(ceilI(t0y_lo - margin), live_y0);
      const I8 r0y1 = vmin(floorI(t0y_hi + margin), live_y1);
      const I8 r1x0 = vmax(ceilI(t1x_lo - margin), live_x0);
      const I8 r1x1 = vmin(floorI(t1x_hi + margin), live_x1);
      const I8 r1y0 = vmax(ceilI(t1y_lo - margin), live_y0);
      const I8 r1y1 = vmin(floorI(t1y_hi + margin), live_y1);
      std::memcpy(rect[0][0], &r0x0, 32);
      std::memcpy(rect[0][1], &r0y0, 32);
      std::memcpy(rect[0][2], &r0x1, 32);
      std::memcpy(rect[0][3], &r0y1, 32);
      std::memcpy(rect[1][0], &r1x0, 32);
      std::memcpy(rect[1][1], &r1y0, 32);
      std::memcpy(rect[1][2], &r1x1, 32);
      std::memcpy(rect[1][3], &r1y1, 32);
      const unsigned bounded_bits = bits8(bounded) & lanes;
      // Most rectangles hold one pixel: test it against the triangle's
      // edges here, eight lanes at once, with testPixels' arithmetic (the
      // same bits), so that testPixels only sees the triangles it may hit.
      const I8 single0 = (r0x0 == r0x1) & (r0y0 == r0y1);
      const I8 single1 = (r1x0 == r1x1) & (r1y0 == r1y1);
      const unsigned hit0 =
          bits8((r0x0 <= r0x1) & (r0y0 <= r0y1) & bounded &
                (~single0 | insideEdges(a.qx0, a.qy0, a.qx1, a.qy1, b.qx0, b.qy0, r0x0, r0y0)));
      const unsigned hit1 =
          bits8((r1x0 <= r1x1) & (r1y0 <= r1y1) & bounded &
                (~single1 | insideEdges(a.qx1, a.qy1, b.qx1, b.qy1, b.qx0, b.qy0, r1x0, r1y0)));
      // Kept triangles of the row's cells: bit i for cell i.
      const size_t kb = static_cast<size_t>(y) * kept_groups + (x0 >> 3);
      const int shift = x0 & 7;
      const unsigned kept0 =
          ((kept_bits[2 * kb] | static_cast<unsigned>(kept_bits[2 * kb + 2]) << 8) >> shift) &
          lanes;
      const unsigned kept1 =
          ((kept_bits[2 * kb + 1] | static_cast<unsigned>(kept_bits[2 * kb + 3]) << 8) >> shift) &
          lanes;
      for (unsigned m = (kept0 | kept1) & lanes & ~bounded_bits; m != 0; m &= m - 1) {
        unboundedCell(x0 + __builtin_ctz(m), y);
      }
      unsigned cells_to_test = ((hit0 & kept0) | (hit1 & kept1)) & lanes;
      for (; cells_to_test != 0; cells_to_test &= cells_to_test - 1) {
        const int i = __builtin_ctz(cells_to_test);
        const int x = x0 + i;
        const float q[8] = {a.qx0[i], a.qy0[i], a.qx1[i], a.qy1[i],
                            b.qx1[i], b.qy1[i], b.qx0[i], b.qy0[i]};
        const uint32_t t0 = 2u * static_cast<uint32_t>(y * cells_x + x);
        const float* p1 = pos + 3 * (y * w + x);
        const float* p2 = p1 + 3;
        const float* p4 = p1 + 3 * w;
        const float* p3 = p4 + 3;
        if ((hit0 & kept0) >> i & 1u) {  // (V1, V2, V4)
          static constexpr int kCorners[3] = {0, 1, 3};
          testPixels(PixelRect{rect[0][0][i], rect[0][1][i], rect[0][2][i], rect[0][3][i]}, true, q,
                     kCorners, p1, p2, p4, t0);
        }
        if ((hit1 & kept1) >> i & 1u) {  // (V2, V3, V4)
          static constexpr int kCorners[3] = {1, 2, 3};
          testPixels(PixelRect{rect[1][0][i], rect[1][1][i], rect[1][2][i], rect[1][3][i]}, true, q,
                     kCorners, p2, p3, p4, t0 + 1);
        }
      }
      a = b;
    }
  };

  while (sp > 0) {
    const Entry e = stack[--sp];
    const Level& level = levels[static_cast<size_t>(e.level)];
    const Box& bx_ = level.boxes[static_cast<size_t>(e.y) * level.width + e.x];
    if (isEmpty(bx_)) {
      continue;
    }
    const PixelRect r = boxRect(bx_.lo, bx_.hi);
    if (r.empty()) {
      continue;
    }
    if (e.level > kBlockLevel) {
      const Level& child = levels[static_cast<size_t>(e.level - 1)];
      const int x_end = std::min(2 * e.x + 2, child.width);
      const int y_end = std::min(2 * e.y + 2, child.height);
      for (int y = 2 * e.y; y < y_end; ++y) {
        for (int x = 2 * e.x; x < x_end; ++x) {
          stack[sp++] = {e.level - 1, x, y};
        }
      }
      continue;
    }
    const int size = 1 << e.level;
    const int x0 = e.x * size, y0 = e.y * size;
    block(x0, y0, std::min(size, cells_x - x0), std::min(size, cells_y - y0));
  }
  for (size_t i = 0; i < n; ++i) {
    if (hit[i] == 0) {
      hits.t[i] = kInf;
      hits.prim[i] = 0;
      hits.u[i] = hits.v[i] = 0.0f;
    }
  }
}

}  // namespace

bool tracerLoopsAvailable(TracerLoops loops) {
  if (loops != TracerLoops::Avx2) {
    return true;
  }
#if LENSLET_TRACER_HAS_AVX2
  return __builtin_cpu_supports("avx2");
#else
  return false;
#endif
}

const char* tracerLoopsName(TracerLoops loops) {
  switch (loops) {
    case TracerLoops::Auto:
      return "auto";
    case TracerLoops::Baseline:
      return "baseline";
    case TracerLoops::Avx2:
      return "avx2";
  }
  return "?";
}

HeightFieldTracer::HeightFieldTracer(TracerLoops loops) {
  if (!tracerLoopsAvailable(loops)) {
    throw std::invalid_argument(std::string("HeightFieldTracer: loops \"") +
                                tracerLoopsName(loops) + "\" cannot run on this CPU or build");
  }
  if (loops == TracerLoops::Auto) {
    loops = tracerLoopsAvailable(TracerLoops::Avx2) ? TracerLoops::Avx2 : TracerLoops::Baseline;
  }
  loops_ = loops;
}

void HeightFieldTracer::setMesh(const GridMesh& mesh, ThreadPool* pool) {
  mesh_ = &mesh;
  const int cw = mesh.width - 1, ch = mesh.height - 1;
  if (cw < 1 || ch < 1) {
    levels_.clear();
    mesh_ = nullptr;
    return;
  }
  // Level sizes down to one box.
  size_t count = 1;
  for (int lw = cw, lh = ch; lw > 1 || lh > 1; lw = (lw + 1) / 2, lh = (lh + 1) / 2) {
    ++count;
  }
  levels_.resize(count);
  for (size_t l = 0, lw = static_cast<size_t>(cw), lh = static_cast<size_t>(ch); l < count;
       ++l, lw = (lw + 1) / 2, lh = (lh + 1) / 2) {
    levels_[l].width = static_cast<int>(lw);
    levels_[l].height = static_cast<int>(lh);
    levels_[l].boxes.resize(lw * lh);
  }
  // Projections through a lens centre need 1 / z, x / z, y / z and z per
  // vertex, as planes (eight neighbours load at once), padded so that a
  // row's last load stays inside (the padding reads as z = 0).
  const size_t vertices = mesh.vertexCount();
  plane_stride_ = vertices + 16;
  planes_.resize(4 * plane_stride_);
  for (size_t p = 0; p < 4; ++p) {
    std::fill_n(planes_.begin() + static_cast<std::ptrdiff_t>(p * plane_stride_ + vertices), 16,
                0.0f);
  }
  // Kept triangles: per group of eight cells, a byte for the first
  // triangles and one for the second (bit i: cell i of the group), with one
  // group of padding per row for blocks that do not start on a group.
  kept_groups_ = (cw + 7) / 8 + 1;
  kept_bits_.assign(2 * static_cast<size_t>(kept_groups_) * ch, 0);

  // Bands of kBand cell rows are independent up to level log2(kBand) of the
  // pyramid (a box there covers kBand rows of cells): each band makes its
  // vertices' planes, kept bits and boxes up to that level, the bands in
  // parallel on the pool; the few boxes above are made after.
  constexpr int kBandLevel = 3;
  constexpr int kBand = 1 << kBandLevel;
  const int bands = (ch + kBand - 1) / kBand;
  const int band_levels = std::min(kBandLevel, static_cast<int>(count) - 1);
  const float* pos = mesh.positions.data();
  const uint8_t* kept = mesh.triangle_kept.data();
  const int w = mesh.width;
  auto unite = [&](size_t l, int x, int y) {
    const Level& below = levels_[l - 1];
    Box b = emptyBox();
    for (int cy = 2 * y; cy < std::min(2 * y + 2, below.height); ++cy) {
      for (int cx = 2 * x; cx < std::min(2 * x + 2, below.width); ++cx) {
        const Box& c = below.boxes[static_cast<size_t>(cy) * below.width + cx];
        if (isEmpty(c)) {
          continue;
        }
        if (isEmpty(b)) {
          b = c;
          continue;
        }
        for (int a = 0; a < 3; ++a) {
          b.lo[a] = std::min(b.lo[a], c.lo[a]);
          b.hi[a] = std::max(b.hi[a], c.hi[a]);
        }
      }
    }
    levels_[l].boxes[static_cast<size_t>(y) * levels_[l].width + x] = b;
  };
  auto band = [&](int b) {
    const int y_begin = b * kBand, y_end = std::min(ch, y_begin + kBand);
    // Vertex rows [y_begin, y_end), and the last band the grid's last row.
    const size_t v_begin = static_cast<size_t>(y_begin) * w;
    const size_t v_end = static_cast<size_t>(y_end == ch ? ch + 1 : y_end) * w;
    for (size_t i = v_begin; i < v_end; ++i) {
      const float* p = pos + 3 * i;
      const float iz = 1.0f / (p[2] != 0.0f ? p[2] : 1.0f);
      planes_[i] = iz;
      planes_[plane_stride_ + i] = p[0] * iz;
      planes_[2 * plane_stride_ + i] = p[1] * iz;
      planes_[3 * plane_stride_ + i] = p[2];
    }
    Level& cells = levels_[0];
    for (int y = y_begin; y < y_end; ++y) {
      for (int x = 0; x < cw; ++x) {
        const size_t cell = static_cast<size_t>(y) * cw + x;
        const bool k0 = kept[2 * cell] != 0, k1 = kept[2 * cell + 1] != 0;
        uint8_t* group = &kept_bits_[2 * (static_cast<size_t>(y) * kept_groups_ + x / 8)];
        group[0] |= static_cast<uint8_t>((k0 ? 1u : 0u) << (x % 8));
        group[1] |= static_cast<uint8_t>((k1 ? 1u : 0u) << (x % 8));
        // Level 0: the cell's kept triangles, padded.
        Box box = emptyBox();
        if (k0 || k1) {
          const float* p1 = pos + 3 * (y * w + x);
          const float* p2 = p1 + 3;
          const float* p4 = p1 + 3 * w;
          const float* p3 = p4 + 3;
          box = Box{{p2[0], p2[1], p2[2]}, {p2[0], p2[1], p2[2]}};
          extend(box, p4);
          if (k0) {
            extend(box, p1);
          }
          if (k1) {
            extend(box, p3);
          }
          for (int a = 0; a < 3; ++a) {
            const float pad =
                kPadAbs + kPadRel * std::max(std::abs(box.lo[a]), std::abs(box.hi[a]));
            box.lo[a] -= pad;
            box.hi[a] += pad;
          }
        }
        cells.boxes[cell] = box;
      }
    }
    // Levels 1 .. band_levels: unions of up to 2 x 2 children, all inside
    // this band.
    for (int l = 1; l <= band_levels; ++l) {
      const Level& here = levels_[static_cast<size_t>(l)];
      const int ly_end = std::min(here.height, (y_begin + kBand) >> l);
      for (int y = y_begin >> l; y < ly_end; ++y) {
        for (int x = 0; x < here.width; ++x) {
          unite(static_cast<size_t>(l), x, y);
        }
      }
    }
  };
  if (pool != nullptr && pool->threadCount() > 1) {
    pool->parallelFor(static_cast<size_t>(bands), [&](size_t begin, size_t end) {
      for (size_t b = begin; b < end; ++b) {
        band(static_cast<int>(b));
      }
    });
  } else {
    for (int b = 0; b < bands; ++b) {
      band(b);
    }
  }
  // The levels above the bands' (a few thousand boxes).
  for (size_t l = static_cast<size_t>(band_levels) + 1; l < count; ++l) {
    for (int y = 0; y < levels_[l].height; ++y) {
      for (int x = 0; x < levels_[l].width; ++x) {
        unite(l, x, y);
      }
    }
  }
}

void HeightFieldTracer::intersect(const RayPacket16& rays, HitPacket16& hits) const {
  if (empty()) {
    for (int k = 0; k < kPacket; ++k) {
      hits.t[k] = kInf;
      hits.prim[k] = 0;
      hits.u[k] = hits.v[k] = 0.0f;
    }
    return;
  }
  if (loops_ == TracerLoops::Avx2) {
    intersectAvx2(rays, hits);
  } else {
    intersectBaseline(rays, hits);
  }
}

void HeightFieldTracer::intersectBaseline(const RayPacket16& rays, HitPacket16& hits) const {
  traceLoops<kLanesPerTrace>(levels_, *mesh_, rays, hits);
}

void HeightFieldTracer::intersectLens(const LensRays& rays, LensHits& hits) const {
  if (empty()) {
    hits.resize(static_cast<size_t>(rays.width) * static_cast<size_t>(rays.height));
    return;
  }
  if (loops_ == TracerLoops::Avx2) {
    intersectLensAvx2(rays, hits);
  } else {
    intersectLensBaseline(rays, hits);
  }
}

void HeightFieldTracer::intersectLensBaseline(const LensRays& rays, LensHits& hits) const {
  rasterLens(levels_, *mesh_, planes_.data(), plane_stride_, kept_bits_.data(), kept_groups_, rays,
             hits);
}

#if LENSLET_TRACER_HAS_AVX2
LENSLET_TARGET_AVX2 void HeightFieldTracer::intersectLensAvx2(const LensRays& rays,
                                                              LensHits& hits) const {
  rasterLens(levels_, *mesh_, planes_.data(), plane_stride_, kept_bits_.data(), kept_groups_, rays,
             hits);
}
#else
void HeightFieldTracer::intersectLensAvx2(const LensRays& rays, LensHits& hits) const {
  rasterLens(levels_, *mesh_, planes_.data(), plane_stride_, kept_bits_.data(), kept_groups_, rays,
             hits);
}
#endif

#if LENSLET_TRACER_HAS_AVX2
LENSLET_TARGET_AVX2 void HeightFieldTracer::intersectAvx2(const RayPacket16& rays,
                                                          HitPacket16& hits) const {
  traceLoops<kLanesPerTrace>(levels_, *mesh_, rays, hits);
}
#else
void HeightFieldTracer::intersectAvx2(const RayPacket16& rays, HitPacket16& hits) const {
  traceLoops<kLanesPerTrace>(levels_, *mesh_, rays, hits);
}
#endif

}  // namespace lenslet
