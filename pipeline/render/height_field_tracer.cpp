#include "pipeline/render/height_field_tracer.h"

#include <algorithm>
#include <cmath>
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

constexpr int kLanes = 16;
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
[[gnu::always_inline]] inline float slab(const Lanes& r, const Box& b, float* entry) {
  float best = kInf;
  for (int k = 0; k < kLanes; ++k) {
    const float x0 = (b.lo[0] - r.ox[k]) * r.ix[k], x1 = (b.hi[0] - r.ox[k]) * r.ix[k];
    const float y0 = (b.lo[1] - r.oy[k]) * r.iy[k], y1 = (b.hi[1] - r.oy[k]) * r.iy[k];
    const float z0 = (b.lo[2] - r.oz[k]) * r.iz[k], z1 = (b.hi[2] - r.oz[k]) * r.iz[k];
    const float tmin =
        fmax(fmax(fmin(x0, x1), fmin(y0, y1)), fmax(fmin(z0, z1), r.tnear[k]));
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
[[gnu::always_inline]] inline void triangle(Lanes& r, const float* p0, const float* p1,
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
    const float vol = ax * bcx + ay * bcy + az * bcz;
    const bool pos = w0 >= 0.0f && w1 >= 0.0f && w2 >= 0.0f;
    const bool neg = w0 <= 0.0f && w1 <= 0.0f && w2 <= 0.0f;
    const float inv = 1.0f / (den != 0.0f ? den : 1.0f);
    const float t = vol * inv;
    const bool take =
        r.live[k] != 0 && (pos || neg) && den != 0.0f && t >= r.tnear[k] && t < r.tfar[k];
    r.tfar[k] = take ? t : r.tfar[k];
    r.u[k] = take ? w1 * inv : r.u[k];
    r.v[k] = take ? w2 * inv : r.v[k];
    r.prim[k] = take ? prim : r.prim[k];
    r.hit[k] = take ? -1 : r.hit[k];
  }
}

[[gnu::always_inline]] inline float largestFar(const Lanes& r) {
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

[[gnu::always_inline]] inline void traceLoops(const std::vector<Level>& levels,
                                              const GridMesh& mesh, const RayPacket16& rays,
                                              HitPacket16& hits) {
  Lanes r;
  bool any = false;
  for (int k = 0; k < kLanes; ++k) {
    const bool live = rays.valid[k] != 0;
    any = any || live;
    r.live[k] = live ? -1 : 0;
    r.ox[k] = live ? rays.org_x[k] : 0.0f;
    r.oy[k] = live ? rays.org_y[k] : 0.0f;
    r.oz[k] = live ? rays.org_z[k] : 0.0f;
    r.dx[k] = live ? rays.dir_x[k] : 0.0f;
    r.dy[k] = live ? rays.dir_y[k] : 0.0f;
    r.dz[k] = live ? rays.dir_z[k] : 1.0f;
    r.tnear[k] = live ? rays.tnear[k] : 1.0f;
    r.tfar[k] = live ? rays.tfar[k] : 0.0f;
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
    hits.t[k] = hit ? r.tfar[k] : kInf;
    hits.prim[k] = hit ? r.prim[k] : 0;
    hits.u[k] = hit ? r.u[k] : 0.0f;
    hits.v[k] = hit ? r.v[k] : 0.0f;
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

void HeightFieldTracer::setMesh(const GridMesh& mesh) {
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
  // Level 0: each cell's kept triangles, padded.
  const float* pos = mesh.positions.data();
  const uint8_t* kept = mesh.triangle_kept.data();
  const int w = mesh.width;
  Level& cells = levels_[0];
  for (int y = 0; y < ch; ++y) {
    for (int x = 0; x < cw; ++x) {
      const size_t cell = static_cast<size_t>(y) * cw + x;
      const bool k0 = kept[2 * cell] != 0, k1 = kept[2 * cell + 1] != 0;
      Box b = emptyBox();
      if (k0 || k1) {
        const int v1 = y * w + x;
        const float* p1 = pos + 3 * v1;
        const float* p2 = p1 + 3;
        const float* p4 = p1 + 3 * w;
        const float* p3 = p4 + 3;
        b = Box{{p2[0], p2[1], p2[2]}, {p2[0], p2[1], p2[2]}};
        extend(b, p4);
        if (k0) {
          extend(b, p1);
        }
        if (k1) {
          extend(b, p3);
        }
        for (int a = 0; a < 3; ++a) {
          const float pad = kPadAbs + kPadRel * std::max(std::abs(b.lo[a]), std::abs(b.hi[a]));
          b.lo[a] -= pad;
          b.hi[a] += pad;
        }
      }
      cells.boxes[cell] = b;
    }
  }
  // Upper levels: unions of up to 2 x 2 children.
  for (size_t l = 1; l < count; ++l) {
    const Level& below = levels_[l - 1];
    Level& here = levels_[l];
    for (int y = 0; y < here.height; ++y) {
      for (int x = 0; x < here.width; ++x) {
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
        here.boxes[static_cast<size_t>(y) * here.width + x] = b;
      }
    }
  }
}

void HeightFieldTracer::intersect(const RayPacket16& rays, HitPacket16& hits) const {
  if (empty()) {
    for (int k = 0; k < kLanes; ++k) {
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
  traceLoops(levels_, *mesh_, rays, hits);
}

#if LENSLET_TRACER_HAS_AVX2
LENSLET_TARGET_AVX2 void HeightFieldTracer::intersectAvx2(const RayPacket16& rays,
                                                          HitPacket16& hits) const {
  traceLoops(levels_, *mesh_, rays, hits);
}
#else
void HeightFieldTracer::intersectAvx2(const RayPacket16& rays, HitPacket16& hits) const {
  traceLoops(levels_, *mesh_, rays, hits);
}
#endif

}  // namespace lenslet
