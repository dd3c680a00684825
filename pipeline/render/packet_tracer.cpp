#include "pipeline/render/packet_tracer.h"

#include <cstddef>
#include <limits>

namespace lenslet {

void LensRays::resize(int w, int h) {
  width = w;
  height = h;
  const size_t n = static_cast<size_t>(w) * static_cast<size_t>(h);
  valid.assign(n, 0);
  for (std::vector<float>* a : {&org_x, &org_y, &org_z, &dir_x, &dir_y, &dir_z, &tnear, &tfar}) {
    a->resize(n);
  }
}

void LensHits::resize(size_t n) {
  t.assign(n, std::numeric_limits<float>::infinity());
  prim.assign(n, 0);
  u.assign(n, 0.0f);
  v.assign(n, 0.0f);
}

void PacketTracer::intersectLens(const LensRays& rays, LensHits& hits) const {
  hits.resize(static_cast<size_t>(rays.width) * static_cast<size_t>(rays.height));
  RayPacket16 packet;
  HitPacket16 hit;
  size_t index[16] = {};
  for (int by = 0; by < rays.height; by += 4) {
    for (int bx = 0; bx < rays.width; bx += 4) {
      bool any = false;
      for (int k = 0; k < 16; ++k) {
        const int x = bx + (k & 3);
        const int y = by + (k >> 2);
        packet.valid[k] = 0;
        if (x >= rays.width || y >= rays.height) {
          continue;
        }
        const size_t i = static_cast<size_t>(y) * static_cast<size_t>(rays.width) + x;
        index[k] = i;
        if (rays.valid[i] == 0) {
          continue;
        }
        any = true;
        packet.valid[k] = -1;
        packet.org_x[k] = rays.org_x[i];
        packet.org_y[k] = rays.org_y[i];
        packet.org_z[k] = rays.org_z[i];
        packet.dir_x[k] = rays.dir_x[i];
        packet.dir_y[k] = rays.dir_y[i];
        packet.dir_z[k] = rays.dir_z[i];
        packet.tnear[k] = rays.tnear[i];
        packet.tfar[k] = rays.tfar[i];
      }
      if (!any) {
        continue;
      }
      intersect(packet, hit);
      for (int k = 0; k < 16; ++k) {
        if (packet.valid[k] == 0) {
          continue;
        }
        hits.t[index[k]] = hit.t[k];
        hits.prim[index[k]] = hit.prim[k];
        hits.u[index[k]] = hit.u[k];
        hits.v[index[k]] = hit.v[k];
      }
    }
  }
}

}  // namespace lenslet
