#pragma once
// A ray tracer made for the grid mesh: the mesh is a height field over the
// depth image, so its bounding volumes need no build, only a pyramid of
// boxes over blocks of grid cells, made in one pass per frame. Level 0 holds
// one box per grid cell (the cell's kept triangles), level k one per
// 2^k x 2^k block, up to a single box.
//
// Two ways to use it:
// - intersect(): a packet of rays descends the pyramid together, nearest
//   block first, and tests only the two triangles of the cells it reaches.
// - intersectLens(): all rays of an elemental image pass through one lens
//   centre c, so a box or triangle can be projected through c onto the
//   panel, and only the pixels inside that projection's bounding rectangle
//   (with a margin for float rounding) can hit it. The pyramid is walked
//   once per lens down to blocks of 8 x 8 cells, each box culled against
//   the lens's pixels; a reached block's rows of 8 cells are projected and
//   bounded in vector lanes, and each kept triangle whose rectangle holds a
//   pixel is tested against the few pixels under its projection, with the
//   same ray-triangle test as the packets. Rays that miss everything cost
//   nothing. This is what the renderer uses.
//
// Same answers as RayScene on the same mesh: the same grid triangles (a
// triangle the mesh does not keep is never tested, as Embree's filter
// rejects it), closest hit in [tnear, tfar], Embree's barycentric
// convention, and a watertight triangle test: each edge's test is computed
// from that edge's two vertices only, so a ray cannot slip between two
// triangles that share an edge.
//
// The loops are compiled twice, for baseline x86-64 (SSE2: the 8-lane
// vectors run as pairs) and for AVX2, and the constructor picks one from the
// CPU's features (as the Kinect v2 depth decoder does); TracerLoops picks
// one explicitly, for tests. Both give bit-identical results: no FMA.

#include <cstdint>
#include <vector>

#include "pipeline/mesh/grid_mesh.h"
#include "pipeline/render/packet_tracer.h"
#include "pipeline/render/thread_pool.h"

namespace lenslet {

enum class TracerLoops { Auto, Baseline, Avx2 };
// Whether this build and CPU can run `loops` (Auto and Baseline: always).
bool tracerLoopsAvailable(TracerLoops loops);
const char* tracerLoopsName(TracerLoops loops);

class HeightFieldTracer : public PacketTracer {
 public:
  // Throws std::invalid_argument when `loops` cannot run here.
  explicit HeightFieldTracer(TracerLoops loops = TracerLoops::Auto);

  // Builds the pyramid of `mesh` (which must outlive the next tracing calls
  // and stay unchanged until then), in bands of cell rows over `pool` if
  // given (the same boxes either way).
  // Runs on: the calling thread, plus the pool's workers if given.
  void setMesh(const GridMesh& mesh, ThreadPool* pool = nullptr);

  bool empty() const override { return mesh_ == nullptr || mesh_->kept_count == 0; }
  void intersect(const RayPacket16& rays, HitPacket16& hits) const override;
  void intersectLens(const LensRays& rays, LensHits& hits) const override;

  // Baseline or Avx2, never Auto.
  TracerLoops loops() const { return loops_; }
  int levels() const { return static_cast<int>(levels_.size()); }

  struct Box {
    float lo[3];
    float hi[3];
  };
  struct Level {
    int width = 0, height = 0;  // boxes
    std::vector<Box> boxes;     // row-major
  };
  // Level l of the pyramid, 0 <= l < levels().
  const Level& level(int l) const { return levels_[static_cast<size_t>(l)]; }

 private:
  void intersectBaseline(const RayPacket16& rays, HitPacket16& hits) const;
  void intersectAvx2(const RayPacket16& rays, HitPacket16& hits) const;
  void intersectLensBaseline(const LensRays& rays, LensHits& hits) const;
  void intersectLensAvx2(const LensRays& rays, LensHits& hits) const;

  TracerLoops loops_ = TracerLoops::Baseline;
  const GridMesh* mesh_ = nullptr;
  std::vector<Level> levels_;  // [0] = cells, back() = one box
  // Per vertex, as four planes of plane_stride_ floats: 1 / z, x / z, y / z
  // and z, for projections through a lens centre.
  std::vector<float> planes_;
  size_t plane_stride_ = 0;
  // Which triangles are kept: two bytes (first, second triangles) per
  // group of eight cells, one bit per cell.
  std::vector<uint8_t> kept_bits_;
  int kept_groups_ = 0;  // per cell row
};

}  // namespace lenslet
