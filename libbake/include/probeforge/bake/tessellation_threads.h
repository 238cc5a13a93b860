// libruntime's cull and tally, tessellate and morph passes on TBB's threads, for the tools
// (`probeforge tessellate`, `bench --suite tessellate`): cull and tally in runs of base
// triangles; tessellate and morph as split_tessellation's parts, one task each, the two
// passes as two dispatches. An engine does the same on its own job system
// (tessellation_lod.h, tessellation_split.h); the tallies and pools come out the same bytes
// for any thread count.
#pragma once

#include <cstdint>
#include <vector>

#include "probeforge/runtime/tessellate_triangles.h"
#include "probeforge/runtime/tessellation_lod.h"
#include "probeforge/runtime/tessellation_split.h"

namespace probeforge::bake {

// The threads TBB runs here: every core, or the tools' --threads if fewer.
std::uint32_t tessellation_threads();

// cull_and_tally() with the triangles in runs of 4096, a task each (a tally depends on its
// own triangle alone), the runs' totals added.
runtime::TallyTotals cull_and_tally_parts(const runtime::TessellationMesh& mesh,
                                          const runtime::TessellationCamera& camera,
                                          const runtime::LodSettings& settings,
                                          std::vector<runtime::TriangleTally>& out);

void tessellate_parts(const runtime::TessellationMesh& mesh, const std::vector<runtime::TriangleTally>& tallies,
                      const runtime::PoolAllocation& allocation, const std::vector<runtime::TessellationWork>& work,
                      const std::vector<runtime::TessellationPart>& parts, const runtime::Displacement& displace,
                      std::vector<formats::SubdVertex>& vertex_pool, std::vector<std::uint32_t>& index_pool,
                      runtime::TessellatePath path = runtime::TessellatePath::fastest,
                      runtime::MorphingVertices morphing = runtime::MorphingVertices::write);

// Returns the vertices written, as morph() does.
std::uint64_t morph_parts(const runtime::TessellationMesh& mesh, const std::vector<runtime::TriangleTally>& tallies,
                          const runtime::PoolAllocation& allocation,
                          const std::vector<runtime::TessellationPart>& parts, const runtime::Displacement& displace,
                          std::vector<formats::SubdVertex>& vertex_pool,
                          runtime::TessellatePath path = runtime::TessellatePath::fastest);

}  // namespace probeforge::bake
