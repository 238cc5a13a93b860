// Internal: undisplaced morph on x86-64 in AVX2 lanes (tessellation_morph_x86.cpp), eight
// base triangles of one LOD at a time, a lane each, which tessellation_morph.cpp's
// morph_triangles() takes for LODs 1 to kMorphLanesMaxLod where the processor has AVX2.
#pragma once

#include <cstddef>
#include <cstdint>

#include "probeforge/formats/subd_vertex.h"
#include "probeforge/runtime/tessellation_lod.h"

#if (defined(__GNUC__) || defined(__clang__)) && defined(__x86_64__)
#define PROBEFORGE_MORPH_X86 1

namespace probeforge::runtime {

inline constexpr std::uint32_t kMorphLanes = 8;
// The largest LOD in lanes: the walk is unrolled when compiling (LOD 5, 561 vertices a
// triangle, is partly unrolled already); above it a view has a handful of triangles.
inline constexpr std::uint32_t kMorphLanesMaxLod = 5;

// Up to eight triangles of one LOD, what the morph reads of each, gathered as they are
// listed (lanes by field, so the setup loads each field of eight at once).
struct MorphLaneBatch {
  alignas(32) std::uint32_t triangle[kMorphLanes];
  alignas(32) float edge_lods[3][kMorphLanes];
  alignas(32) std::uint32_t corner[3][kMorphLanes];
  alignas(32) float position[3][3][kMorphLanes];  // corner, coordinate, lane
  formats::SubdVertex* out[kMorphLanes];          // the triangle's first vertex in the pool
  std::uint32_t count = 0;
};

bool morph_lanes_available();  // AVX2

// Adds triangle t (its tally's vertices at `out`) to a batch with room, and fetches its
// vertices' lines for writing: they are written when the batch is full, by which time they
// are in the cache (tessellation_morph_x86.cpp gives what it gained).
inline void morph_lane_add(const TessellationMesh& mesh, const TriangleTally& tally, std::uint32_t t,
                           formats::SubdVertex* out, MorphLaneBatch& batch) {
  const std::uint32_t lane = batch.count++;
  batch.triangle[lane] = t;
  for (std::size_t k = 0; k < 3; ++k) {
    batch.edge_lods[k][lane] = tally.edge_lods[k];
    const std::uint32_t id = mesh.indices[3 * std::size_t(t) + k];
    batch.corner[k][lane] = id;
    for (std::size_t c = 0; c < 3; ++c) batch.position[k][c][lane] = mesh.positions[id][c];
  }
  batch.out[lane] = out;
  const char* line = reinterpret_cast<const char*>(out);
  const char* const end = line + sizeof(formats::SubdVertex) * std::size_t(tally.vertices);
  __builtin_prefetch(end - 1, 1);
  for (; line < end; line += 64) __builtin_prefetch(line, 1);
}

// Writes every vertex of the batch's triangles (each at LOD `lod`, 1 .. kMorphLanesMaxLod,
// its grid's vertex count at `out`), the same bytes as the scalar walk, and empties the
// batch. A batch short of eight is filled with copies of its first triangle (written twice,
// the same bytes). Only where morph_lanes_available().
void morph_lanes_avx2(MorphLaneBatch& batch, std::uint32_t lod);

}  // namespace probeforge::runtime
#endif
