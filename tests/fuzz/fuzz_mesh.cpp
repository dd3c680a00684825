// The mesh readers from arbitrary bytes: the simulator's PLY and OBJ readers
// (sim/world/mesh_file.h) and the binary PLY reader of pipeline/io.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "pipeline/io/ply_writer.h"
#include "sim/world/mesh_file.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  (void)lenslet::sim::parsePly(bytes, "fuzz.ply").ok();
  (void)lenslet::sim::parseObj(bytes, "fuzz.obj").ok();
  (void)lenslet::parsePlyMesh(bytes, "fuzz.ply").ok();
  return 0;
}
