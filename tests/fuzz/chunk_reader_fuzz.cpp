// The chunk reader as the runtime uses it: parse (with and without checksums), then touch
// every element the view exposes through the indices the reader vouched for, then run the
// deep validator. Any out-of-bounds read is an ASan report.
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <vector>

#include "probeforge/formats/chunk.h"
#include "probeforge/formats/validate.h"

using namespace probeforge::formats;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  // Copy into an aligned buffer, as read_file() gives the runtime.
  std::vector<std::byte> file(size);
  if (size) std::memcpy(file.data(), data, size);
  for (bool checksums : {false, true}) {
    ChunkView v;
    if (!read_chunk(file, {checksums}, v).ok()) continue;
    std::uint64_t sink = 0;
    for (std::size_t c = 0; c < v.cells.size(); ++c)
      for (std::uint32_t p : v.cell_probes[c].probe)
        if (p != kInvalidIndex) sink += v.probes[p].flags + v.gbuffers[p].texel[0].sky_visibility + v.depths[p].depth_half[0];
    for (std::uint32_t cell : v.cell_lut)
      if (cell != kInvalidIndex) sink += v.cells[cell].level;
    for (const TessTriangle& t : v.tess_triangles) {
      const TessMaterial& m = v.tess_materials[t.material];
      for (std::uint32_t i : t.vertex) sink += std::uint64_t(v.tess_vertices[i].reserved);
      if (m.kind == kTessHeightMap)  // the map's first and last texel
        sink += v.tess_heights[m.first_height] +
                v.tess_heights[std::size_t(m.first_height) + std::size_t(m.map_width) * m.map_height - 1];
    }
    ValidationReport report;
    validate_chunk(v, "fuzz", report);
    if (sink == 0xFFFFFFFFFFFFFFFFull) return 1;  // keep `sink` alive
  }
  return 0;
}
