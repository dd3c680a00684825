// The mesh readers from arbitrary bytes: the PLY reader (which also reads
// back what pipeline/io/ply_writer.h writes) and the OBJ reader of
// pipeline/io/mesh_reader.h.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "pipeline/io/mesh_reader.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  (void)lenslet::parsePly(bytes, "fuzz.ply").ok();
  (void)lenslet::parseObj(bytes, "fuzz.obj").ok();
  return 0;
}
